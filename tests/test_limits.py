"""The simulation's silent limits made loud: time on the joints' stops, muscles whose length
reaches zero (slack, without force), and the fitter's optional penalty on both."""

import dataclasses
import math

import fake
import numpy as np
import pytest

from salamuscle import analysis
from salamuscle.fitting.objective import Objective
from salamuscle.fitting.spaces import thesis_space
from salamuscle.model import joint, morphology, muscle
from salamuscle.model.parameters import JointLimits, MuscleParameters
from salamuscle.model.target import thesis_target
from salamuscle.model.wave import JointWave
from salamuscle.simulate import simulate

ROBOT = morphology.preset("salamander")
D = 0.095  # m, the muscles' rest length on the salamander's joints


def _prescribed(amplitude, limit, r=0.095, duration=4.0, dt=1e-3):
    """The actuated joints forced through A sin(2 pi t - j): stops at ``limit`` rad."""
    wave = JointWave(np.full(8, amplitude), np.arange(8.0), 1.0)
    params = MuscleParameters.uniform(8, r=r)
    return simulate(
        ROBOT,
        params,
        duration=duration,
        dt=dt,
        mode="prescribed",
        wave=wave,
        joint_limits=JointLimits(angle=limit),
        record_muscles=False,
    )


def test_time_on_a_stop_is_the_time_the_wave_spends_beyond_it():
    """|A sin(2 pi t)| > limit for a fraction 1 - (2/pi) asin(limit/A) of each cycle."""
    amplitude, limit, duration = 0.8, 0.5, 4.0
    traj = _prescribed(amplitude, limit, duration=duration)
    expected = duration * (1 - 2 / math.pi * math.asin(limit / amplitude))
    np.testing.assert_allclose(traj.stop_time[0, :8], expected, atol=0.01)
    np.testing.assert_allclose(traj.angle_range[0, :8, 0], -amplitude, atol=1e-4)
    np.testing.assert_allclose(traj.angle_range[0, :8, 1], amplitude, atol=1e-4)
    assert not (traj.stop_time[0, :8] == 0).any()


def test_no_time_on_a_stop_inside_the_range():
    traj = _prescribed(0.4, 0.5, duration=2.0)
    assert not traj.stop_time[0, :8].any()


def test_the_shortest_muscle_follows_the_geometry_and_can_reach_zero():
    """l = d - r tan(theta/2): with r = 0.139 m a bend of 1.3 rad leaves the inner muscle
    d - r tan(0.65) < 0; with r = 0.05 m it stays positive."""
    for r in (0.139, 0.05):
        traj = _prescribed(1.3, 1.5, r=r, duration=2.0)
        expected = D - r * math.tan(0.65)
        np.testing.assert_allclose(traj.shortest_muscle_length[0], expected, atol=1e-4)
        assert (traj.shortest_muscle_length[0] <= 0).all() == (expected <= 0)


def test_a_muscle_of_no_length_is_slack():
    """At l <= 0 a muscle exerts no force, even fully active and stretched fast; just above
    zero the force-length curve gives its (tiny) value."""
    for length in (0.0, -0.01, -1.0):
        assert muscle.muscle_force(1.0, length, -0.1, 50.0, 0.09, 0.62) == 0.0
        assert muscle.contractile_force(1.0, length, 0.0, 50.0, 0.09, 0.62) == 0.0
    tiny = muscle.muscle_force(1.0, 1e-6, 0.0, 50.0, 0.09, 0.62)
    assert tiny == pytest.approx(50.0 * math.exp(math.log(0.05) * (1 / 0.62) ** 3), rel=1e-3)
    # Bent so far that the left muscle has no length, only the right one pulls.
    theta, r = 1.4, 0.139
    l_left, l_right = joint.muscle_lengths(theta, D, r)
    assert l_left < 0
    f_right = muscle.muscle_force(0.5, l_right, 0.0, 50.0, 0.09, 0.62)
    torque = joint.muscle_joint_torque(theta, 0.0, 1.0, 0.5, 50.0, 0.09, r, D, 0.62)
    assert torque == pytest.approx(-0.5 * r * f_right)


def test_a_swim_and_its_metrics_say_which_limits_it_met():
    traj = _prescribed(0.8, 0.5, r=0.139, duration=3.0)
    result = analysis.analyse(traj, transient=1.0)[0]
    assert result.stop_time_s[:8] == pytest.approx(traj.stop_time[0, :8])
    notes = analysis.limit_warnings(traj.stop_time[0], traj.shortest_muscle_length[0])
    assert len(notes) == 1 and "reached their mechanical stop (1, 2, 3, 4, 5, 6, 7, 8" in notes[0]
    collapsed = _prescribed(1.3, 1.5, r=0.139, duration=2.0)
    notes = analysis.limit_warnings(collapsed.stop_time[0], collapsed.shortest_muscle_length[0])
    assert notes[-1].startswith("16 muscle(s) reached a length of zero or less")
    assert analysis.limit_warnings(np.zeros(18), np.full((8, 2), 0.05)) == []


def test_the_fitter_penalises_limits_only_when_asked():
    space = thesis_space("full", ROBOT)
    target = thesis_target()
    time = np.linspace(0, 6, 601)
    angles = np.stack([target.desired_angles(time) * 0.5] * 3)
    points = np.zeros((3, time.size, 20, 2))
    points[..., 0] = -np.arange(20) * 0.1 + 0.1 * time[None, :, None]
    traj = fake.trajectory(ROBOT, time, angles, points)
    stop = np.zeros((3, 18))
    stop[1, 4] = 1.5  # a quarter of the 6 s run on a stop
    range_ = traj.angle_range.copy()
    range_[2, 0, 1] = 1.4  # joint 1 bent to 1.4 rad: with r = 0.139 m the left muscle collapses
    params = MuscleParameters.uniform(8, r=0.139, n_sets=3)
    traj = dataclasses.replace(
        traj,
        stop_time=stop,
        angle_range=range_,
        inputs=dataclasses.replace(traj.inputs, params=params),
    )
    plain = Objective(ROBOT, space, target, duration=6.0, transient=1.0)
    error = plain.score(traj).error
    assert error == pytest.approx(np.full(3, error[0]))  # the same angles: the same error
    np.testing.assert_allclose(plain.score(traj).fitness, 1 / error)
    strict = dataclasses.replace(plain, limit_penalty=2.0)
    scored = strict.score(traj)
    np.testing.assert_allclose(scored.error, error)  # the error stays the thesis'
    np.testing.assert_allclose(
        scored.fitness, 1 / (error + 2.0 * np.array([0.0, 0.25, 1.0])), rtol=1e-12
    )
    assert scored.summary(2)["shortest_muscle_length_m"][0][0] < 0
    with pytest.raises(Exception, match="limit_penalty"):
        dataclasses.replace(plain, limit_penalty=-1.0)


def test_a_set_that_blew_up_has_no_limits_to_report():
    """Its state went on from rest and may have blown up again: no number is made up."""
    time = np.linspace(0, 6, 601)
    angles = np.zeros((2, time.size, 18))
    angles[1, 300:, 0] = 12.3  # far beyond pi: garbage after the blow-up
    traj = fake.trajectory(ROBOT, time, angles, np.zeros((2, time.size, 20, 2)))
    traj = dataclasses.replace(traj, ok=np.array([True, False]))
    assert np.isnan(traj.shortest_muscle_length[1]).all()
    assert np.isfinite(traj.shortest_muscle_length[0]).all()
    objective = Objective(ROBOT, thesis_space("full", ROBOT), thesis_target(), 6.0, 1.0)
    summary = objective.score(traj).summary(1)
    assert summary["error"] is None and summary["shortest_muscle_length_m"][0] == [None, None]


def test_muscles_faster_than_v_max_are_warned_of():
    """The shipped fit shortens some muscles faster than v_max = 2 l_opt/s, where they give
    no active force (issue 24): the swim counts the share of the window's instants, per
    muscle, and warns of those at 1 % or more."""
    from salamuscle.io.parameter_file import load_parameters
    from salamuscle.swim import prepare_swim, simulate_swim

    robot = morphology.preset("salamander")
    fitted, _ = load_parameters("fitted", robot)
    setup = prepare_swim(robot, fitted, animation=False)
    traj, result, _ = simulate_swim(setup)
    window = analysis.analysis_window(traj.time, 1.0, 5.0)
    v_max = 2.0 * fitted.l_opt[0][:, None]
    share = (traj.muscle_velocity[0, window] >= v_max).mean(axis=0)
    assert np.array_equal(result.over_v_max_share, share)
    assert share.max() > 0.01  # the case the issue found
    [note] = [n for n in result.limit_warnings() if "faster than their v_max" in n]
    assert note.startswith(f"{int((share >= 0.01).sum())} muscle(s)")
    assert result.metrics()["over_v_max_share"] == share.tolist()
