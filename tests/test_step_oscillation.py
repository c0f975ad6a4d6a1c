"""The force-velocity kink in the implicit step, and the watch for step-rate oscillations
(docs/engine.md, "The force-velocity kink")."""

from dataclasses import replace

import numpy as np
import pytest
from fake import trajectory

from salamuscle import analysis
from salamuscle.engine import batch
from salamuscle.engine.forces import JOINT_COLUMNS, JOINT_LIMIT
from salamuscle.engine.lanes import (
    L_ZIG_LONGEST,
    LANE_ROWS,
    LANES,
    START,
    THETAD,
    ZIG_D,
    ZIG_V,
    at,
    lane_at,
    new_arena,
)
from salamuscle.model import morphology, muscle
from salamuscle.model.target import thesis_target
from salamuscle.simulate import RINGING_TIME, simulate
from salamuscle.swim import prepare_swim

V_MAX = 0.18  # m/s: 2 l_opt/s at l_opt = 0.09 m


def _slopes(v, v_other):
    """dF/dv of a fully active muscle at l_opt and F_max 1 N, with the steeper slope."""
    return muscle.muscle_state_steeper_kernel(1.0, 0.09, v, v_other, 1.0, 0.09, 0.6, 2.0)[3]


def test_steeper_slope_takes_the_lengthening_side_across_the_kink():
    # Geyer's one-sided slopes at v = 0 (written out here): -(1 + K)/v_max shortening,
    # -(N - 1)(1 + 7.56 K)/v_max lengthening.
    shortening = -(1 + 5.0) / V_MAX
    lengthening = -(1.5 - 1) * (1 + 7.56 * 5.0) / V_MAX
    assert _slopes(1e-9, 1e-9) == pytest.approx(shortening, rel=1e-6)
    assert _slopes(1e-9, -1e-9) == pytest.approx(lengthening, rel=1e-6)
    assert _slopes(-1e-9, 1e-9) == pytest.approx(lengthening, rel=1e-6)
    # Shortening below v_max the steeper is the one nearer v = 0, and with v_other = v
    # nothing changes.
    for v in (0.02, 0.1):
        alone = muscle.muscle_state_kernel(1.0, 0.09, v, 1.0, 0.09, 0.6, 2.0)[3]
        assert _slopes(v, v) == alone
        assert _slopes(v, 0.5 * v) <= alone


def test_lengthening_and_past_v_max_the_step_takes_the_chord_to_the_kink():
    # The lengthening branch flattens within hundredths of v_max and the curve is flat past
    # v_max: a tangent there would see no damping. The chord from v to v = 0, from the
    # public force-velocity curve: (f_v(v) - f_v(0)) / v.
    for v in (-0.001, -0.02, -0.1, -0.5, V_MAX, 2.0 * V_MAX):
        chord = (muscle.force_velocity(v, V_MAX) - 1.0) / v
        tangent = muscle.muscle_state_kernel(1.0, 0.09, v, 1.0, 0.09, 0.6, 2.0)[3]
        assert _slopes(v, v) == pytest.approx(chord, rel=1e-12)
        assert _slopes(v, v) <= tangent
    assert (
        _slopes(-0.1, -0.1)
        < 20 * muscle.muscle_state_kernel(1.0, 0.09, -0.1, 1.0, 0.09, 0.6, 2.0)[3]
    )
    # Past v_max the muscle gives no force but the step still damps it.
    assert _slopes(2.0 * V_MAX, 2.0 * V_MAX) == pytest.approx(-1.0 / (2.0 * V_MAX))
    # The chord is no steeper than the kink itself: the step is not over-damped near it.
    lengthening = -(1.5 - 1) * (1 + 7.56 * 5.0) / V_MAX
    assert lengthening < _slopes(-1e-4, -1e-4) < 0.0


def _start_on_target(robot):
    wave = thesis_target().joint_wave(1.0)
    n_all = robot.n_joints + len(robot.tail.segments)
    angles, rates = np.zeros(n_all), np.zeros(n_all)
    na = robot.n_joints
    angles[:na] = wave.angles(np.array([0.0]))[0]
    h = 1e-6
    rates[:na] = (wave.angles(np.array([h]))[0] - wave.angles(np.array([-h]))[0]) / (2 * h)
    return angles, rates


def test_fitted_muscles_started_on_the_target_do_not_ring():
    # Issue 21: before the cure BDF2 at 2 ms locked into a sawtooth here for the whole
    # run (joint rates of 50-60 rad/s, error 0.85); the 1 ms run is the truth to meet.
    robot = morphology.preset("salamander")
    setup = prepare_swim(robot, animation=False, step_check=False)
    angles, rates = _start_on_target(robot)
    runs = {
        dt: simulate(
            robot,
            setup.params,
            setup.stimulation,
            6.0,
            dt,
            water=setup.water,
            w=setup.w,
            initial_angles=angles,
            initial_velocities=rates,
            record_muscles=False,
            energy_model=None,
        )
        for dt in (2e-3, 1e-3)
    }
    coarse, fine = runs[2e-3], runs[1e-3]
    assert coarse.ok[0] and not coarse.rang[0]
    assert coarse.step_oscillation[0] < RINGING_TIME
    # Past the start's transient (the joints start moving, the tail at rest) the rates
    # stay those of the finer step: no sawtooth.
    after = coarse.time >= 1.0
    peak = [np.abs(t.joint_velocities[0, after]).max() for t in (coarse, fine)]
    assert peak[0] < 1.1 * peak[1] < 10.0
    target = thesis_target()
    errors = [analysis.trajectory_error(t, target, 3.0, 1.0)[0] for t in (coarse, fine)]
    assert errors[0] == pytest.approx(errors[1], rel=0.01)


def _watch(rates):
    """Feed a joint's rates step by step through the engine's watch; the longest run of
    zigzag steps it kept, in steps."""
    arena = new_arena(1)
    lane = np.zeros(LANE_ROWS * int(LANES))
    joints = np.zeros((1, JOINT_COLUMNS))
    joints[0, JOINT_LIMIT] = np.pi
    arena[at(1, ZIG_V) : at(1, ZIG_V) + LANES] = rates[0]
    arena[at(1, ZIG_D) : at(1, ZIG_D) + LANES] = 0.0
    for v in rates[1:]:
        arena[at(1, THETAD + START) : at(1, THETAD + START) + LANES] = v
        batch._watch(arena, lane, joints, 1, 2e-3)
    return lane[lane_at(L_ZIG_LONGEST)]


def test_the_watch_counts_runs_of_step_rate_zigzags():
    smooth = np.sin(np.linspace(0.0, 6.0, 200)) * 5.0
    assert _watch(smooth) == 0
    sawtooth = 2.0 + 3.0 * (-1.0) ** np.arange(40)  # second differences of 12 rad/s
    # The first change has no last one to reverse: 38 zigzag steps in a row.
    assert _watch(sawtooth) == 38
    # Small alternations (second differences under 0.5 (1 + |rate|)) are not counted.
    assert _watch(2.0 + 0.2 * (-1.0) ** np.arange(40)) == 0
    # Two runs: the longest is kept.
    broken = np.concatenate([sawtooth[:11], np.full(5, sawtooth[10]), sawtooth[:21]])
    assert _watch(broken) == 19


def test_a_set_that_rang_scores_no_error_and_no_fitness():
    robot = morphology.preset("salamander", tail=False)
    time = np.linspace(0.0, 10.0, 1001)
    angles = np.zeros((2, time.size, robot.n_joints))
    points = np.zeros((2, time.size, robot.n_joints + 2, 2))
    traj = trajectory(robot, time, angles, points)
    rang = replace(traj, step_oscillation=np.array([0.0, RINGING_TIME]))
    assert list(rang.rang) == [False, True]
    error = analysis.trajectory_error(rang, thesis_target())
    assert np.isfinite(error[0]) and error[1] == np.inf
