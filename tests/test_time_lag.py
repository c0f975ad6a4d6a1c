"""One time lag: a parameter set's lag delays whatever stimulation drives its muscles, once,
the trajectory records what it applied, and fitting, swimming and the timing analysis all
see the same stimulation."""

import numpy as np
import pytest

from salamuscle import analysis
from salamuscle.base.errors import InputError
from salamuscle.fitting.objective import Objective
from salamuscle.fitting.spaces import thesis_space
from salamuscle.model import morphology
from salamuscle.model.emg import LEFT, RIGHT, ReconstructedEMG, RecordedEMG, Stimulation
from salamuscle.model.parameters import MuscleParameters
from salamuscle.model.target import thesis_target
from salamuscle.simulate import simulate
from salamuscle.swim import prepare_swim, simulate_swim

ROBOT = morphology.preset("salamander")
PATTERN = ReconstructedEMG.for_robot(ROBOT)
QUIET = {"energy_model": None, "record_interval": 0.005}


def _lagged(lags):
    """The robot-test muscles, one set per time lag (s)."""
    uniform = MuscleParameters.uniform(8, n_sets=len(lags))
    return MuscleParameters(uniform.f_max, uniform.l_opt, uniform.r, np.asarray(lags))


def test_the_recorded_stimulation_is_the_pattern_delayed_by_each_sets_lag():
    lags = np.array([0.0, 0.2, 0.55])
    params = _lagged(lags)
    traj = simulate(ROBOT, params, PATTERN, duration=2.0, **QUIET)
    for p, lag in enumerate(lags):
        # Burst onsets move by the lag: the right muscle of joint 1 first fires at t = lag.
        np.testing.assert_allclose(traj.stimulation[p], PATTERN.at(traj.time - lag), atol=1e-12)
        first = traj.time[np.flatnonzero(traj.stimulation[p, :, 0, RIGHT] > 0)[0]]
        assert lag < first <= lag + 0.005 + 1e-9


def test_bursts_and_a_table_with_the_same_lag_drive_the_same_motion():
    """The engine delays a table (a sampled stimulation) as it delays the bursts: the bursts
    under a lag of 0.3 s, and the bursts sampled 0.3 s late and given no lag, swim alike. A
    sampled stimulation under a lag is zero before its first sample, then delayed."""
    dt = 5e-4
    lagged = MuscleParameters.uniform(8, time_lag=0.3)
    bursts = simulate(ROBOT, lagged, PATTERN, 2.0, dt, **QUIET)
    delayed = simulate(ROBOT, None, PATTERN.sample(2.0, dt, time_lag=0.3), 2.0, dt, **QUIET)
    np.testing.assert_allclose(delayed.stimulation, bursts.stimulation, atol=1e-12)
    np.testing.assert_allclose(delayed.joint_angles, bursts.joint_angles, atol=2e-3)
    table = simulate(ROBOT, lagged, PATTERN.sample(2.0, dt), 2.0, dt, **QUIET)
    early = table.time < 0.3 - 1e-9
    assert not table.stimulation[0, early].any()
    np.testing.assert_allclose(
        table.stimulation[0, ~early], PATTERN.at(table.time[~early] - 0.3), atol=1e-9
    )


def test_a_recorded_emg_repeats_under_its_lag(tmp_path):
    """A recorded EMG of one cycle, delayed: the engine repeats it, so the delayed recording
    is the pattern delayed, from the first instant on."""
    time = np.arange(0, 1.0005, 0.0005)
    record = RecordedEMG(time, PATTERN.at(time))
    params = MuscleParameters.uniform(8, time_lag=0.4)
    traj = simulate(ROBOT, params, record, duration=2.0, dt=5e-4, **QUIET)
    np.testing.assert_allclose(traj.stimulation[0], PATTERN.at(traj.time - 0.4), atol=2e-3)


def test_swim_error_equals_the_objective_error_for_a_lagged_set():
    """What is fitted is what is swum: the objective and the swim, at the same step and
    integrator, give one set with a time lag of 0.35 s the same error."""
    space = thesis_space("full", ROBOT)
    unit = np.full((1, space.dimension), 0.5)
    unit[0, -1] = 0.35  # the time lag's place in its range [0, 1) s
    params = space.decode(unit)
    assert params.time_lag[0] == pytest.approx(0.35)
    target = thesis_target()
    objective = Objective(
        ROBOT, space, target, duration=4.0, transient=1.0, dt=2e-3, integrator="bdf2"
    )
    fitted = objective.evaluate(unit).error[0]
    setup = prepare_swim(ROBOT, params, 1.0, 4.0, 2e-3, target=target, transient=1.0)
    _, swum, _ = simulate_swim(setup)
    assert swum.error == pytest.approx(fitted, rel=1e-12)
    # Without the lag the gait differs: the lag is not lost on the way either.
    unlagged = MuscleParameters(params.f_max, params.l_opt, params.r, np.zeros(1))
    setup0 = prepare_swim(ROBOT, unlagged, 1.0, 4.0, 2e-3, target=target, transient=1.0)
    assert abs(simulate_swim(setup0)[1].error - fitted) > 1e-3


def test_the_timing_analysis_sees_the_stimulation_that_drove_the_muscles():
    """Onsets found by the timing analysis are the bursts' onsets delayed by the lag."""
    f, lag = 1.0, 0.25
    traj = simulate(ROBOT, _lagged([0.0, lag]), PATTERN, 4.0, 2e-3, record_interval=2e-3)
    result = analysis.analyse(traj, transient=1.0)
    for p, shift in enumerate((0.0, lag)):
        timing = result[p].timing
        expected = PATTERN.onset_cycles[:, LEFT] + f * shift  # cycles
        # A half-sine burst crosses the 5 % threshold 0.016 duty cycles after its onset.
        expected = expected + np.arcsin(0.05) / np.pi * PATTERN.duty_cycles
        found = f * (timing.onset - timing.cycle_start[:, None])
        gap = np.mod(found - expected + 0.5, 1.0) - 0.5
        assert np.nanmax(np.abs(gap)) < 3e-3  # the 2 ms recording interval, in cycles
        # Only a burst still rising when the window ends (its peak unseen) is left out.
        start = np.mod(PATTERN.onset_cycles[:, LEFT] + f * shift, 1.0)
        peak = timing.cycle_start[:, None] + (start + 0.5 * PATTERN.duty_cycles) / f
        assert (np.isnan(found) == (peak > traj.time[-1])).all()


def test_a_stimulation_of_the_wrong_shape_is_refused():
    bad = Stimulation(np.arange(0, 1.01, 0.01), np.zeros((101, 3, 2)))
    with pytest.raises(InputError, match="3 joints"):
        simulate(ROBOT, stimulation=bad, duration=1.0)
