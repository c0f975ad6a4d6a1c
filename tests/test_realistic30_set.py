"""The shipped fit of the 30-segment robot: it meets issue 21's error of 0.15, the swim and
the fit score it alike, and the head's joints it fits sit where their muscles' balance puts
them, whatever their strength (why its EMG wave is the bending wave's, docs/fitting.md)."""

import dataclasses
import json

import numpy as np
import pytest
from clirun import cli

from salamuscle import analysis
from salamuscle.fitting.run import FitConfig
from salamuscle.fitting.store import RunStore
from salamuscle.io.parameter_file import fitted_emg_wave_speed, load_parameters
from salamuscle.model import morphology

NAME = "fitted-realistic-30"
R30 = morphology.preset("realistic-30")


def test_the_30_segment_set_swims_under_the_goal_and_the_fit_scores_the_same(tmp_path):
    """`swim` takes the set's EMG wave (0.7 BL per cycle) from the set, passes its own
    step check and scores at most 0.15; the fit's objective scores the same set with the
    same error, to 1e-9. A fit started at the set swims a first swarm a 1e-12 step away
    from it, whose error is the set's to 3e-4: fifteen random 1e-12 steps moved this set's
    error by up to 1.4e-4 relative (most likely the kink where a muscle past v_max drops
    its force; docs/fitting.md), so no search reproduces it to more digits than that."""
    assert fitted_emg_wave_speed(NAME) == pytest.approx(0.7)
    swum = cli(
        "swim", "--robot", "realistic-30", "--params", NAME, "--no-animation",
        "--out", tmp_path / "swim",
    )  # fmt: skip
    assert swum.returncode == 0, swum.stdout + swum.stderr
    assert "swims at its own step" in swum.stdout
    metrics = json.loads((tmp_path / "swim" / "metrics.json").read_text())
    assert metrics["error"] <= 0.15
    config = FitConfig(robot="realistic-30", emg_wave_speed=fitted_emg_wave_speed(NAME))
    _, objective = config.build()
    params, _ = load_parameters(NAME, R30)
    scored = objective.score(objective.simulate(params)).error[0]
    assert scored == pytest.approx(metrics["error"], rel=1e-9)
    store = tmp_path / "runs.sqlite"
    done = cli(
        "fit", "--robot", "realistic-30", "--start", NAME, "--emg-wave-speed", "0.7",
        "--sigma0", "1e-12", "--population", "4", "--iterations", "1",
        "--store", store, "--name", "warm",
    )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    fitted = RunStore(store).run("warm").best_evaluation["error"]
    assert fitted == pytest.approx(metrics["error"], rel=3e-4)


def test_the_head_joints_follow_their_muscles_balance_not_their_strength():
    """The fitted head muscles hold joints 1-3 at the angle where the left and right
    muscles' forces balance: every force of a muscle scales with F_max, so scaling the
    first six joints' F_max by 1/2 to 4 leaves those joints' amplitude and phase within
    a few per cent, while taking the muscles away lets them swing freely."""
    config = FitConfig(robot="realistic-30", emg_wave_speed=fitted_emg_wave_speed(NAME))
    _, objective = config.build()
    params, _ = load_parameters(NAME, R30)
    scales = np.array([1.0, 0.5, 2.0, 4.0, 0.0])
    f_max = np.repeat(params.f_max, scales.size, axis=0)
    f_max[:, :6] *= scales[:, None]
    batch = dataclasses.replace(
        params,
        f_max=f_max,
        l_opt=np.repeat(params.l_opt, scales.size, axis=0),
        r=np.repeat(params.r, scales.size, axis=0),
        time_lag=np.repeat(params.time_lag, scales.size),
    )
    traj = objective.simulate(batch)
    window = analysis.analysis_window(traj.time, config.frequency, config.transient)
    t = traj.time[window]
    # Each joint's first Fourier coefficient at the beat: amplitude and phase.
    c = 2 * np.mean(traj.actuated_angles[:, window, :3] * np.exp(-2j * np.pi * t)[:, None], axis=1)
    amplitude, phase = np.abs(c), np.angle(c)
    np.testing.assert_allclose(amplitude[1:4], amplitude[[0, 0, 0]], rtol=0.05)
    np.testing.assert_allclose(phase[1:4], phase[[0, 0, 0]], atol=0.05)
    assert np.all(amplitude[4] > 5 * amplitude[0])  # free joints swing far wider
