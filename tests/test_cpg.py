"""The EMG CPG (`salamuscle.model.cpg`): known answers of coupled phase oscillators, the
engine's integration against scipy's, and the locked chain against the reconstructed EMG."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from salamuscle.base.errors import InputError
from salamuscle.io.cpg_file import cpg_from_table, load_cpg
from salamuscle.io.parameter_file import load_parameters
from salamuscle.model import morphology
from salamuscle.model.cpg import CPG, DriveMapping, integrate, muscle_stretch
from salamuscle.model.emg import ReconstructedEMG
from salamuscle.model.parameters import MuscleParameters
from salamuscle.simulate import simulate

ROBOT = morphology.salamander()
TWO_PI = 2 * math.pi


def _pair(bias: float, drives=(3.5, 3.5), weight: float = 2.0) -> CPG:
    """Two oscillators (one joint, left and right) coupled both ways with ``bias``."""
    weights = np.array([[0.0, weight], [weight, 0.0]])
    phase_bias = np.array([[0.0, bias], [-bias, 0.0]])
    mapping = DriveMapping()
    mean = 0.5 * (drives[0] + drives[1])
    return CPG(
        weights=weights,
        phase_bias=phase_bias,
        duty=np.array([0.4]),
        drive=mean,
        turning=drives[0] - drives[1],
        initial_phase=np.array([0.3, 2.5]),
        initial_amplitude=np.array([0.1, 0.2]),
        mapping=mapping,
    )


def _wrapped(x):
    return (x + math.pi) % TWO_PI - math.pi


def test_two_coupled_oscillators_lock_at_the_phase_bias():
    run = integrate(_pair(1.0), 20.0, 0.01)
    # theta_1 - theta_0 -> phi_01 (the bias of oscillator 0 towards 1)
    assert _wrapped(run.phase[-1, 1] - run.phase[-1, 0] - 1.0) == pytest.approx(0.0, abs=1e-7)


@pytest.mark.parametrize("drive", [1.0, 2.0, 3.5, 6.0, 10.0])
def test_the_frequency_follows_the_drive(drive):
    run = integrate(_pair(math.pi, drives=(drive, drive)), 10.0, 0.01)
    rate = (run.phase[-1] - run.phase[-101]) / (TWO_PI * 1.0)
    assert rate == pytest.approx(0.2 * drive + 0.3, rel=1e-7)
    assert run.amplitude[-1] == pytest.approx(0.04 * drive + 0.66, rel=1e-7)


@pytest.mark.parametrize("drive", [0.5, 10.5])
def test_outside_the_drive_range_the_oscillators_stop(drive):
    run = integrate(_pair(math.pi, drives=(drive, drive)), 10.0, 0.01)
    assert run.amplitude[-1] == pytest.approx([0.0, 0.0], abs=1e-6)
    # without intrinsic frequency only the (vanishing) coupling turns the phases
    assert np.abs(run.phase[-1] - run.phase[-101]).max() < 1e-3
    assert run.stimulation[-1].max() < 1e-6


def test_the_locked_chain_fires_the_reconstructed_emg():
    cpg = CPG.for_robot(ROBOT, 1.0)
    run = integrate(cpg, 3.0, 1e-3)
    emg = ReconstructedEMG.for_robot(ROBOT).at(run.time)
    # the drive of 1 Hz is 3.5 to within round-off: a phase error of 1e-7 rad
    assert np.abs(run.stimulation - emg).max() < 1e-6


def test_from_any_start_the_chain_locks_to_the_emgs_pattern():
    cpg = CPG.for_robot(ROBOT, 1.2, emg_wave_speed=1.6)
    rng = np.random.default_rng(7)
    start = replace(
        cpg,
        initial_phase=rng.uniform(0, TWO_PI, cpg.n_oscillators),
        initial_amplitude=np.zeros(cpg.n_oscillators),
    )
    run = integrate(start, 25.0, 1e-3)
    # the drive of 1.2 Hz bursts at 0.84, the EMG at 0.8 whatever its frequency
    peak = float(cpg.intrinsic_amplitude[0])
    emg = ReconstructedEMG.for_robot(ROBOT, 1.6, frequency=1.2, amplitude=peak)
    # the locked chain is the EMG shifted in time: find the shift from the right muscle
    # of joint 1, whose EMG onset is 0
    shift = -(run.phase[-1, 1] / TWO_PI - 1.2 * run.time[-1]) / 1.2
    tail = run.time > 20.0
    expected = emg.at(run.time[tail] - shift)
    assert np.abs(run.stimulation[tail] - expected).max() < 1e-4
    assert run.amplitude[-1] == pytest.approx(cpg.intrinsic_amplitude, abs=1e-6)


def test_the_engine_with_a_locked_chain_swims_the_reconstructed_emg():
    # same set, same time lag: the CPG's bursts are the EMG's to round-off
    params, _ = load_parameters("fitted", ROBOT)
    emg = simulate(ROBOT, params, ReconstructedEMG.for_robot(ROBOT), 2.0)
    cpg = simulate(ROBOT, params, CPG.for_robot(ROBOT, 1.0), 2.0)
    assert params.time_lag[0] > 0.1
    assert np.abs(cpg.stimulation - emg.stimulation).max() < 1e-9
    assert np.abs(cpg.joint_angles - emg.joint_angles).max() < 1e-8
    assert cpg.oscillator_frequency == pytest.approx([1.0], rel=1e-9)


def _closed_loop(
    gains: float, n_sets: int = 2, duration: float = 2.0, lead: float = 0.0, **options
):
    params = MuscleParameters.uniform(ROBOT.n_joints, n_sets=n_sets)
    f_max = params.f_max * np.linspace(1.0, 0.4, n_sets)[:, None]
    params = replace(params, f_max=f_max)
    cpg = CPG.for_robot(
        ROBOT, 1.0, feedback_phase=gains, feedback_amplitude=gains / 20, feedback_lead=lead
    )
    return simulate(ROBOT, params, cpg, duration, **options), cpg


def test_without_feedback_the_oscillators_ignore_the_body_to_the_bit():
    traj, _ = _closed_loop(0.0)
    # two bodies of different muscles move differently...
    assert np.abs(traj.joint_angles[0] - traj.joint_angles[1]).max() > 0.05
    # ...and drive the same oscillators, to the bit
    assert np.array_equal(traj.oscillators[0], traj.oscillators[1])
    assert np.array_equal(traj.stimulation[0], traj.stimulation[1])


def test_with_feedback_the_body_moves_the_oscillators():
    traj, _ = _closed_loop(5.0)
    assert np.abs(traj.oscillators[0, -1, :, 0] - traj.oscillators[1, -1, :, 0]).max() > 1e-2


@pytest.mark.parametrize("lead", [0.0, 0.1])
def test_the_engines_oscillators_follow_scipys_integration_of_the_same_equations(lead):
    dt = 1e-3
    traj, cpg = _closed_loop(5.0, n_sets=1, duration=3.0, lead=lead, dt=dt, record_interval=dt)
    angles = traj.actuated_angles[0]
    spline = CubicSpline(traj.time, angles)
    d = ROBOT.segment_lengths[: ROBOT.n_joints]
    r = traj.params.r[0]
    rate = spline.derivative()

    def stretch(t):
        return muscle_stretch(spline(t), d, r, rate(t), lead)

    reference = integrate(cpg, 3.0, dt, stretch=stretch)
    phase_error = np.abs(traj.oscillators[0, :, :, 0] - reference.phase).max()
    amplitude_error = np.abs(traj.oscillators[0, :, :, 1] - reference.amplitude).max()
    # second order: about (omega dt)^2 of the phase a cycle
    assert phase_error < 2e-3
    assert amplitude_error < 1e-3
    # and the feedback did act: the oscillators left the open loop's phases
    open_loop = integrate(
        replace(cpg, feedback_phase=None, feedback_amplitude=None, feedback_lead=None), 3.0, dt
    )
    assert np.abs(open_loop.phase - reference.phase).max() > 20 * phase_error


def test_a_drive_difference_turns_the_body_towards_the_stronger_side():
    rate = {}
    for turning in (-4.0, 0.0, 4.0):
        cpg = CPG.for_robot(ROBOT, 1.0, turning=turning)
        traj = simulate(ROBOT, None, cpg, 8.0, record_muscles=False)
        late = traj.time > 4.0
        rate[turning] = np.polyfit(traj.time[late], traj.head_pose[0, late, 2], 1)[0]
    # rad/s; straight ahead the start's asymmetry leaves a slow drift
    assert rate[4.0] > rate[0.0] + 0.03
    assert rate[-4.0] < rate[0.0] - 0.03


def test_bad_cpg_input_is_refused_in_one_sentence():
    cpg = CPG.for_robot(ROBOT, 1.0)
    with pytest.raises(InputError, match="drive must be >= 0"):
        replace(cpg, drive=-1.0)
    with pytest.raises(InputError, match="16 x 16 matrix"):
        replace(cpg, weights=np.zeros((15, 16)))
    with pytest.raises(InputError, match="frequency must lie in"):
        CPG.for_robot(ROBOT, 5.0)
    with pytest.raises(InputError, match="one value or 8"):
        CPG.for_robot(ROBOT, 1.0, feedback_phase=np.ones(3))
    with pytest.raises(InputError, match="unknown key 'drve'"):
        cpg_from_table({"drve": 2.0}, ROBOT, 1.0, None, "cpg.toml")
    with pytest.raises(InputError, match="weights must be a 16 x 16 matrix"):
        cpg_from_table({"weights": [[0.0] * 16] * 3}, ROBOT, 1.0, None, "cpg.toml")


def test_a_cpg_file_sets_drive_turning_and_gains(tmp_path):
    path = tmp_path / "cpg.toml"
    path.write_text("drive = 4.5\nturning = 0.5\nfeedback_phase = [1, 2, 3, 4, 5, 6, 7, 8]\n")
    cpg = load_cpg(path, ROBOT)
    assert cpg.drive == 4.5 and cpg.turning == 0.5
    assert cpg.intrinsic_frequency[0] == pytest.approx(0.2 * 4.5 + 0.3)
    assert cpg.intrinsic_amplitude[:2] == pytest.approx([0.04 * 4.75 + 0.66, 0.04 * 4.25 + 0.66])
    assert cpg.feedback_phase.tolist() == [1, 2, 3, 4, 5, 6, 7, 8]
    assert load_cpg("chain", ROBOT, 1.0).frequency == pytest.approx(1.0)


def test_swim_with_a_cpg_reports_what_python_computes(tmp_path):
    from clirun import cli

    from salamuscle.swim import prepare_swim, simulate_swim, swimming_frequency

    path = tmp_path / "cpg.toml"
    path.write_text("feedback_phase = 3.0\nfeedback_amplitude = 0.2\n")
    out = tmp_path / "out"
    args = ["swim", "--cpg", str(path), "--duration", "7", "--no-animation", "--no-step-check"]
    result = cli(*args, "--out", str(out))
    assert result.returncode == 0, result.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    cpg = load_cpg(path, ROBOT, 1.0, 1.0)
    setup = prepare_swim(ROBOT, None, duration=7.0, cpg=cpg, step_check=False)
    traj, analysed, _ = simulate_swim(setup)
    beat = swimming_frequency(setup, traj)
    # feedback moved the frequency off the intrinsic 1 Hz, and both paths say by how much
    assert abs(beat - 1.0) > 1e-3
    assert metrics["run"]["cpg"]["frequency_hz"] == pytest.approx(beat, rel=1e-12)
    assert metrics["run"]["cpg"]["intrinsic_frequency_hz"] == pytest.approx(1.0)
    assert metrics["error"] == pytest.approx(analysed.error, rel=1e-12)
    page = (out / "report.html").read_text()
    assert "<h2>CPG</h2>" in page and "The oscillators: bursts along the body" in page
    assert (out / "figures" / "cpg.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("drive = -2.0\n", "drive must be >= 0"),
        ("drive = 12.0\n", "outside the mapping's range"),
        ("weights = [[0.0, 1.0]]\n", "weights must be a 16 x 16 matrix"),
        ("start = 'random'\n", "start must be one of"),
        ("frequency = 3.0\n", "frequency must lie in"),
    ],
)
def test_a_bad_cpg_file_exits_2_in_one_sentence(tmp_path, text, message):
    from clirun import cli

    path = tmp_path / "cpg.toml"
    path.write_text(text)
    result = cli("swim", "--cpg", str(path), "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    assert message in result.stderr
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_a_cpg_fit_exports_its_cpg_and_swims_its_own_error(tmp_path):
    """Fit on `full+cpg` (each set its own feedback gains and wave speed), export, swim:
    the exported file carries the CPG, and the swim scores the fit's error."""
    from clirun import fit_export_swim

    from salamuscle.io.parameter_file import fitted_cpg

    done = fit_export_swim(tmp_path, "full+cpg", "c")
    table = fitted_cpg(done.exported)
    assert set(table) == {"feedback_phase", "feedback_amplitude", "feedback_lead", "emg_wave_speed"}
    assert done.metrics["run"]["cpg"]["feedback_phase_rad_s"] == [table["feedback_phase"]] * 8
    assert done.metrics["error"] == pytest.approx(done.fitted_error, rel=1e-9)


def test_a_cpg_fits_timing_is_the_timing_its_swim_measures():
    """The timing term of a CPG set, from its recorded oscillators, against the swim's
    analysis of the same run, from the stimulation the engine recorded."""
    from salamuscle import analysis
    from salamuscle.fitting.objective import Objective
    from salamuscle.fitting.spaces import thesis_space
    from salamuscle.model.target import thesis_target

    params, _ = load_parameters("fitted", ROBOT)
    cpg = CPG.for_robot(ROBOT, 1.0, feedback_phase=4.0, feedback_lead=0.1)
    space = thesis_space("full+cpg", ROBOT)
    objective = Objective(ROBOT, space, thesis_target(), duration=8.0, transient=4.0,
                          timing_weight=1.0)  # fmt: skip
    traj = simulate(ROBOT, params, cpg, 8.0)
    beat = float(traj.oscillator_frequency[0])
    assert abs(beat - 1.0) > 1e-3
    swum = analysis.analyse(traj, transient=4.0, frequency=beat)[0].timing.onset_phase
    np.testing.assert_allclose(objective.onsets(traj)[0], swum, atol=1e-9)
