"""The CPG run in the modules (salamuscle.robot.module_cpg): modules exchanging their
oscillators integrate the chain's equations (scipy's solve_ivp the reference), lock at the
phase biases over the bus, refuse couplings past a neighbour; the frames; the emulated
robot swimming on it as the engine does, and its faults."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from clirun import cli

from salamuscle import analysis
from salamuscle.base.errors import InputError
from salamuscle.io.parameter_file import load_parameters
from salamuscle.model import morphology
from salamuscle.model.cpg import CPG, integrate, muscle_stretch
from salamuscle.model.target import thesis_target
from salamuscle.robot import defaults
from salamuscle.robot.codec import Codec
from salamuscle.robot.config import RobotConfig
from salamuscle.robot.controller import LoopSettings, check_setup
from salamuscle.robot.drive import Drive
from salamuscle.robot.emulator import Faults
from salamuscle.robot.firmware import ModuleFirmware
from salamuscle.robot.module_cpg import ModuleOscillators
from salamuscle.robot.protocol import DBC_FILE
from salamuscle.robot.session import emulate
from salamuscle.simulate import simulate

ROBOT = morphology.salamander()
PARAMS = load_parameters("fitted", ROBOT)[0]
NJ = ROBOT.n_joints
H = 1e-3


def chain_over_bus(cpg: CPG, every: int, duration: float, angles=None) -> np.ndarray:
    """The modules' oscillators (N, 3) after ``duration`` s of 1 ms ticks, each module
    sending its state to every other every ``every`` ticks (no bus delay), the joints at
    ``angles(t)`` -> (angles, rates) (default straight)."""
    modules = [
        ModuleOscillators(cpg, j, ROBOT.segment_lengths[j], PARAMS.r[0][j], 0.0) for j in range(NJ)
    ]
    for m in modules:
        m.start(0.0)
    for k in range(1, round(duration / H) + 1):
        t = k * H
        theta, rate = (np.zeros(NJ), np.zeros(NJ)) if angles is None else angles(t)
        for j, m in enumerate(modules):
            m.advance(t, theta[j], rate[j], silence_s=1.0)
        if k % every == 0:
            for j, m in enumerate(modules):
                for other in modules:
                    other.on_state(t, j, *m.frame_values())
    return np.concatenate([m.state[:2] for m in modules])


def travelling_wave(t: float) -> tuple[np.ndarray, np.ndarray]:
    phase = 2 * np.pi * (t - 0.1 * np.arange(NJ))
    return 0.3 * np.sin(phase), 0.6 * np.pi * np.cos(phase)


def test_modules_exchanging_their_oscillators_integrate_the_chains_equations():
    cpg = CPG.for_robot(ROBOT, 1.0, feedback_phase=5.0, feedback_amplitude=0.25, feedback_lead=0.1)
    duration = 3.0
    state = chain_over_bus(cpg, 1, duration, travelling_wave)
    # Each module reads its joint at its tick and holds that over the tick before: to
    # second order in the tick, the smooth wave read half a tick ahead.
    rest, r = ROBOT.segment_lengths, PARAMS.r[0]

    def stretch(t):
        angle, rate = travelling_wave(t + 0.5 * H)
        return muscle_stretch(angle, rest, r, rate, 0.1)

    reference = integrate(cpg, duration, H, stretch=stretch, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(state[:, 0], reference.phase[-1], atol=5e-3)
    np.testing.assert_allclose(state[:, 1], reference.amplitude[-1], atol=1e-5)
    # the feedback did move the oscillators: the comparison is not of two free chains
    assert np.abs(integrate(cpg, duration, H).phase[-1] - state[:, 0]).max() > 0.05


@pytest.mark.parametrize("every", [5, 50])
def test_an_unlocked_chain_locks_at_its_phase_biases_over_the_bus(every):
    cpg = CPG.for_robot(ROBOT, 1.0)
    rng = np.random.default_rng(1)
    shaken = replace(cpg, initial_phase=cpg.initial_phase + rng.uniform(-1.0, 1.0, 2 * NJ))
    state = chain_over_bus(shaken, every, 4.0)
    # locked: theta_i - theta_k = -phi_ik along every coupling
    pairs, values = cpg.edges()
    lag = state[pairs[:, 0], 0] - state[pairs[:, 1], 0] + values[:, 1]
    np.testing.assert_allclose(np.angle(np.exp(1j * lag)), 0.0, atol=0.01)
    reference = integrate(shaken, 4.0, H)
    np.testing.assert_allclose(state[:, 0], reference.phase[-1], atol=5e-3)


def test_a_cpg_coupled_past_its_neighbours_is_refused():
    cpg = CPG.for_robot(ROBOT, 1.0)
    weights = cpg.weights.copy()
    weights[0, 4] = 5.0  # joint 3's left pulls joint 1's
    far = replace(cpg, weights=weights)
    with pytest.raises(InputError, match=r"only with their neighbours'.*joint 3.*joint 1"):
        ModuleOscillators(far, 0, 0.05, 0.02, 0.0)
    loop = LoopSettings(architecture="modules")
    drive = Drive(ROBOT, "muscle", PARAMS, far)
    with pytest.raises(InputError, match="--architecture head"):
        check_setup(RobotConfig.default(), NJ, loop, drive)


def test_the_drive_and_the_oscillators_cross_the_bus(tmp_path):
    codec = Codec(RobotConfig.default())
    frame = codec.decode(codec.drive_broadcast(3.25, -0.4, 17))
    assert (frame.kind, frame.module, frame.sequence) == ("drive_broadcast", codec.broadcast, 17)
    assert frame.value == pytest.approx(3.25) and frame.extra == pytest.approx((-0.4,))
    frame = codec.decode(codec.oscillator_state(5, (1.3, -0.2), (0.81, -0.012), 257, 0.0024))
    assert (frame.kind, frame.module, frame.sequence) == ("oscillator_state", 5, 257 % 8)
    phases = np.array([frame.value, frame.extra[0]])
    np.testing.assert_allclose(phases, [0.3, 0.8], atol=0.5 / 4096)
    np.testing.assert_allclose(frame.extra[1:3], [0.81, -0.012], atol=0.5e-3)
    assert codec.stamp_of(frame) == pytest.approx(0.0024, abs=1.01e-4)
    with pytest.raises(InputError, match=r"amplitude_left = 3\.0 does not fit"):
        codec.oscillator_state(5, (0.0, 0.5), (3.0, 0.0), 0, 0.0)
    with pytest.raises(InputError, match=r"drive = -1\.0 does not fit"):
        codec.drive_broadcast(-1.0, 0.0)
    # A DBC without the CPG's frames still runs the modules on the EMG, not on a CPG.
    builtin = Path(__file__).parents[1] / "src/salamuscle/robot/data" / DBC_FILE
    text = builtin.read_text()
    start = text.index("BO_ 49 DriveBroadcast")
    end = text.index("\n\n", start)
    lines = [x for x in text.replace(text[start:end], "").splitlines() if " 49 " not in x]
    dbc = tmp_path / "no_cpg.dbc"
    dbc.write_text("\n".join(lines))
    config = RobotConfig.default().with_protocol(dbc=dbc)
    loop = LoopSettings(architecture="modules")
    check_setup(config, NJ, loop, Drive(ROBOT, "muscle", PARAMS))
    with pytest.raises(InputError, match=r"no message .DriveBroadcast..*with a CPG"):
        check_setup(config, NJ, loop, Drive(ROBOT, "muscle", PARAMS, CPG.for_robot(ROBOT)))


def engine_and_modules(cpg: CPG, duration: float, **options):
    engine = simulate(
        ROBOT, PARAMS, cpg, duration, motor_armature=defaults.MOTOR_ARMATURE, record_muscles=False
    )
    loop = LoopSettings(duration_s=duration, architecture="modules")
    return engine, emulate(ROBOT, Drive(ROBOT, "muscle", PARAMS, cpg), loop, **options)


def test_the_modules_swim_on_their_cpg_as_the_engine_does():
    # Default latencies, 8 ms drive broadcasts, 1 kHz modules, oscillator frames every 5 ms,
    # and the stretch feedback on: the gait the engine swims with the modules' armature.
    cpg = CPG.for_robot(ROBOT, 1.0, feedback_phase=3.0)
    duration, transient = 6.0, 3.0
    engine, run = engine_and_modules(cpg, duration)
    target = thesis_target()
    simulated = analysis.trajectory_error(engine, target, transient, 1.0)[0]
    emulated = analysis.trajectory_error(run.trajectory, target, transient, 1.0)[0]
    assert emulated < 1.25 * simulated
    assert engine.oscillator_frequency[0] < 0.995  # the feedback slowed the beat ...
    assert run.trajectory.oscillator_frequency == pytest.approx(
        engine.oscillator_frequency, rel=3e-3
    )  # ... in the modules as in the engine
    heard = [f for f in run.emulator.received if f.kind == "drive_broadcast"]
    assert len(heard) == NJ * run.summary.cycles  # one broadcast per period per module
    assert sum(run.summary.rejected.values()) == 0  # the head decodes the modules' frames
    assert np.isnan(run.log["torque_1"]).all()
    for ticks in run.emulator.module_log.values():
        assert ticks[-1][1].torque == 0.0 and ticks[-1][1].oscillators is not None
    assert run.summary.unconfirmed_zeros == ()


def test_the_broadcast_drive_sets_the_modules_oscillators():
    # A module built on a straight chain takes the turning the head broadcasts: its
    # amplitudes go to the drive mapping's R(d +- turning/2), its frequency to nu(d).
    cpg = CPG.for_robot(ROBOT, 1.0)
    module = ModuleFirmware(Drive(ROBOT, "muscle", PARAMS, cpg), 2, torque_limit_nm=1e3)
    drive = cpg.mapping.drive_for(1.5)
    module.on_drive(0.0, drive, 4.0)
    for k in range(1, 1501):
        if k % 8 == 0:
            module.on_drive(k * H, drive, 4.0)
        out = module.tick(k * H, 0.0)
    expected = cpg.mapping.amplitude(np.array([drive + 2.0, drive - 2.0]))
    np.testing.assert_allclose(out.oscillators[:, 1], expected, atol=1e-3)
    assert module.oscillators.nodes[0, 0] == pytest.approx(2 * np.pi * 1.5)


def test_a_stamped_frame_counts_from_the_broadcast_whatever_its_wait():
    # Every node takes a drive broadcast at the same instant: a frame stamped against it
    # places its phases at the instant they held, however long it waited on the bus.
    drive = Drive(ROBOT, "muscle", PARAMS, CPG.for_robot(ROBOT, 1.0))
    sender, receiver = (ModuleFirmware(drive, j, frame_s=1.35e-4) for j in (3, 4))
    for m in (sender, receiver):
        m.on_drive(0.100, 3.5, 0.0, 257)
    sender.tick(0.1023, 0.0)
    phases, amplitudes, sync, stamp = sender.state_frame()
    assert sync == 257 % 8 and stamp == pytest.approx(0.0023)
    codec = Codec(RobotConfig.default())
    frame = codec.decode(codec.oscillator_state(4, phases, amplitudes, sync, stamp))
    assert codec.stamp_of(frame) == pytest.approx(0.0023, abs=1.01e-4)  # 0.2 ms counts
    receiver.on_state(0.1061, 3, phases, amplitudes, frame.sequence, codec.stamp_of(frame))
    slot = 2 + list(receiver.oscillators.neighbours).index(2 * 3)
    assert receiver.oscillators._heard_at[slot] == pytest.approx(0.1023, abs=1.01e-4)
    # a sync this module never took (or no stamp): the frame's own bus time is all it knows
    receiver.on_state(0.1061, 3, phases, amplitudes, (sync + 1) % 8, stamp)
    assert receiver.oscillators._heard_at[slot] == pytest.approx(0.1061 - 1.35e-4)
    frame = codec.decode(codec.oscillator_state(4, phases, amplitudes, 0, None))
    assert codec.stamp_of(frame) is None


def test_a_dead_module_splits_the_chain_and_the_others_beat_on():
    cpg = CPG.for_robot(ROBOT, 1.0)
    loop = LoopSettings(duration_s=4.0, architecture="modules")
    faults = Faults(dead_modules={4: 1.5}, lost_state_probability=0.3)
    run = emulate(ROBOT, Drive(ROBOT, "muscle", PARAMS, cpg), loop, faults=faults)
    assert run.summary.stop_reason is None
    log = run.emulator.module_log
    dead_joint = RobotConfig.default().module_ids.index(4)
    for ident, ticks in log.items():
        times = np.array([t for t, _ in ticks])
        phase = np.array([out.oscillators[0, 0] for _, out in ticks])
        if ident == 4:
            assert times[-1] < 1.5 + 1e-9  # it died
            continue
        late = times > 2.5  # its neighbours dropped it from the coupling by then
        frequency = np.polyfit(times[late], phase[late], 1)[0] / (2 * np.pi)
        assert frequency == pytest.approx(1.0, abs=5e-3), ident
    # the living neighbours of the dead module still swim their muscles
    for j in (dead_joint - 1, dead_joint + 1):
        ident = RobotConfig.default().module_ids[j]
        states = {out.state for t, out in log[ident] if 2.5 < t < 3.9}  # before the exit zeros
        assert states == {"muscles"}


def test_robot_emulate_runs_the_cpg_in_the_modules(tmp_path):
    out = tmp_path / "emulated"
    done = cli(
        "robot", "emulate", "--architecture", "modules", "--params", "fitted", "--cpg",
        "chain", "--frequency", "1", "--duration", "3", "--state-period", "0.01",
        "--no-animation", "--out", out,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    assert (out / "report.html").exists()
    refused = cli(
        "robot", "emulate", "--architecture", "modules", "--cpg", "chain", "--state-period",
        "0", "--out", tmp_path / "x",
    )  # fmt: skip
    assert refused.returncode == 2 and "oscillator state period" in refused.stderr
    assert "Traceback" not in refused.stderr
    refused = cli(
        "robot", "emulate", "--architecture", "modules", "--cpg", "chain", "--state-period",
        "0.001", "--out", tmp_path / "x",
    )  # fmt: skip
    assert refused.returncode == 2 and "108% of the 1000 kbit/s bus" in refused.stderr
