"""Target kinematics: the thesis table, CSV files, the desired angles, and the table carried
along the body to robots with other joints."""

from dataclasses import replace

import numpy as np
import pytest
from clirun import cli as run

from salamuscle.base.errors import InputError
from salamuscle.fitting.objective import Objective
from salamuscle.fitting.spaces import thesis_space
from salamuscle.fitting.store import RunStore
from salamuscle.model import morphology
from salamuscle.model.morphology import Robot
from salamuscle.model.target import (
    Target,
    carry_along_body,
    joint_spans_bl,
    target_for_robot,
    target_from_csv,
    thesis_target,
    write_target_csv,
)
from salamuscle.swim import prepare_swim, simulate_swim


def test_thesis_target_follows_summed_lags():
    t = thesis_target()
    # At 2*pi*f*t = Phi_8 joint 8 crosses zero upwards; Phi_8 = sum of the lags = 5.59 rad.
    time = np.array([5.59 / (2 * np.pi)])
    theta = t.desired_angles(time)
    assert theta[0, 7] == pytest.approx(0.0, abs=1e-12)
    assert theta[0, 0] == pytest.approx(0.085 * np.sin(5.59))
    assert thesis_target("sinefit").amplitude_rad[0] == 0.073


def test_desired_angles_at_another_frequency_keep_the_phases():
    t = thesis_target()
    # Half a period at 0.5 Hz is 1 s: sin(pi - Phi_j) = sin(Phi_j).
    theta = t.desired_angles(np.array([1.0]), frequency=0.5)
    np.testing.assert_allclose(
        theta[0], t.amplitude_rad * np.sin(t.cumulative_phase_rad), atol=1e-15
    )


def test_csv_round_trip_with_spread(tmp_path):
    t = Target([0.1, 0.2, 0.3], [np.nan, 0.5, 0.6], [0.01, 0.02, 0.03], [np.nan, 0.1, 0.2])
    path = write_target_csv(t, tmp_path / "target.csv")
    back = target_from_csv(path)
    np.testing.assert_allclose(back.amplitude_rad, [0.1, 0.2, 0.3])
    np.testing.assert_allclose(back.phase_lag_rad[1:], [0.5, 0.6])
    np.testing.assert_allclose(back.amplitude_sd_rad, [0.01, 0.02, 0.03])
    assert np.isnan(back.phase_lag_sd_rad[0])


def test_csv_without_spread_columns(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("# source: made up\njoint,amplitude_rad,phase_lag_rad\n1,0.1,\n2,0.2,0.7\n")
    t = target_from_csv(path)
    assert t.source == "made up"
    assert np.all(np.isnan(t.amplitude_sd_rad))
    np.testing.assert_allclose(t.cumulative_phase_rad, [0.0, 0.7])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("joint,amplitude_rad\n1,0.1\n", "lacks the column"),
        ("joint,amplitude_rad,phase_lag_rad,colour\n1,0.1,,red\n", "unknown column"),
        ("joint,amplitude_rad,phase_lag_rad\n1,abc,\n", "not a number"),
        ("joint,amplitude_rad,phase_lag_rad\n2,0.1,\n", "numbered 1, 2"),
        ("joint,amplitude_rad,phase_lag_rad\n1,-0.1,\n", "amplitude"),
        ("joint,amplitude_rad,phase_lag_rad\n1,0.1,\n2,0.1\n", "cells"),
    ],
)
def test_bad_csv_is_refused_with_a_sentence(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=message):
        target_from_csv(path)


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="cannot read"):
        target_from_csv(tmp_path / "none.csv")


# Thesis table 2.1 ((max-min)/2 row and lags), written out here as the independent truth.
TABLE_AMPLITUDE = np.array([0.085, 0.110, 0.171, 0.228, 0.260, 0.261, 0.392, 0.462])
TABLE_LAG = np.array([0.91, 1.14, 0.81, 0.63, 0.64, 0.67, 0.79])


def _split_in_two(robot):
    """``robot`` with every module cut into two equal halves (same BL reference)."""
    halves = []
    for module in robot.modules:
        half = replace(module, length=module.length / 2, mass=module.mass / 2)
        halves += [half, replace(half, kind="body") if module.kind == "head" else half]
    return Robot(f"{robot.name}-halves", tuple(halves), robot.tail, robot.reference_length)


def test_carried_to_the_salamander_robot_the_rule_gives_table_2_1_back():
    source = morphology.salamander()
    for robot in (source, source.without_tail(), morphology.salamander(shaped=True)):
        back = carry_along_body(thesis_target(), source, robot)
        np.testing.assert_allclose(back.amplitude_rad, TABLE_AMPLITUDE, rtol=0, atol=1e-12)
        np.testing.assert_allclose(back.phase_lag_rad[1:], TABLE_LAG, rtol=0, atol=1e-12)
    # A target with the robot's own joint count is the robot's target, untouched.
    own = thesis_target()
    assert target_for_robot(source, own) is own


def test_a_joint_bends_the_body_from_mid_module_to_mid_module():
    """Modules of 0.1, 0.3 and 0.2 m on a 1 m body: the joints bend (0.1 + 0.3)/2 and
    (0.3 + 0.2)/2 BL, not the module behind alone (the muscle rest length)."""
    head = morphology.salamander().modules[0]
    modules = tuple(
        replace(head, kind=kind, length=length)
        for kind, length in (("head", 0.1), ("body", 0.3), ("body", 0.2))
    )
    robot = Robot("uneven", modules, None, 1.0)
    np.testing.assert_allclose(joint_spans_bl(robot), [0.2, 0.25], rtol=1e-12)
    np.testing.assert_allclose(robot.segment_lengths, [0.3, 0.2])


def test_a_robot_of_half_segments_gets_half_the_angles_of_the_same_wave():
    source = morphology.salamander()
    half = _split_in_two(source)
    t = target_for_robot(half)
    assert half.n_joints == 17 and t.n_joints == 17
    old = slice(1, None, 2)  # the split robot's joints 2, 4, ..., 16 stand where 1..8 stood
    np.testing.assert_allclose(half.joint_positions_bl[old], source.joint_positions_bl)
    # Each joint bends half the stretch of body: half the angle at the old joints, the mean
    # of the two neighbours' halves between them, the end value held outside.
    np.testing.assert_allclose(t.amplitude_rad[old], TABLE_AMPLITUDE / 2, rtol=0, atol=1e-12)
    middle = (TABLE_AMPLITUDE[:-1] + TABLE_AMPLITUDE[1:]) / 4
    np.testing.assert_allclose(t.amplitude_rad[2:-1:2], middle, rtol=0, atol=1e-12)
    assert t.amplitude_rad[0] == pytest.approx(TABLE_AMPLITUDE[0] / 2, abs=1e-12)
    assert t.amplitude_rad[-1] == pytest.approx(TABLE_AMPLITUDE[-1] / 2, abs=1e-12)
    # The same wave: half of each lag at each half step, the end lags per BL continued, so
    # the wave speed 2 pi ds / lag (BL per cycle) is the salamander robot's everywhere.
    lags = np.concatenate([[TABLE_LAG[0]], np.repeat(TABLE_LAG, 2), [TABLE_LAG[-1]]]) / 2
    np.testing.assert_allclose(t.phase_lag_rad[1:], lags, rtol=0, atol=1e-12)
    speed = 2 * np.pi * np.diff(half.joint_positions_bl) / t.phase_lag_rad[1:]
    salamander_speed = 2 * np.pi * np.diff(source.joint_positions_bl) / TABLE_LAG
    np.testing.assert_allclose(speed[1:-1], np.repeat(salamander_speed, 2), rtol=1e-12)


def test_a_linear_body_wave_is_carried_exactly_to_the_30_segment_model():
    """A made-up wave with curvature amplitude kappa(s) = 0.3 + 2 s rad/BL and phase
    Phi(s) = 7.5 s rad, sampled at the salamander robot's joints: at the 30-segment model's
    joints it must give kappa(s') d' and Phi(s') (held curvature outside the known span)."""
    source, robot = morphology.salamander(), morphology.preset("realistic-30")
    s, d = source.joint_positions_bl, 0.095 / source.reference_length
    wave = Target((0.3 + 2.0 * s) * d, np.concatenate([[np.nan], 7.5 * np.diff(s)]), np.nan, np.nan)
    t = target_for_robot(robot, wave)
    s_new, d_new = robot.joint_positions_bl, (0.855 / 30) / robot.reference_length
    assert np.sum(s_new < s[0]) == 3 and np.sum(s_new > s[-1]) == 3  # both ends extrapolated
    kappa = 0.3 + 2.0 * np.clip(s_new, s[0], s[-1])
    np.testing.assert_allclose(t.amplitude_rad, kappa * d_new, rtol=1e-12)
    np.testing.assert_allclose(t.phase_lag_rad[1:], 7.5 * np.diff(s_new), rtol=1e-12)
    assert "carried along the body" in t.source


def test_a_target_that_cannot_be_carried_is_refused_in_one_sentence():
    robot = morphology.preset("realistic-30")
    five = Target(np.full(5, 0.1), np.full(5, 0.5), np.nan, np.nan)
    with pytest.raises(InputError, match="a target of 5 joints cannot be derived for robot"):
        target_for_robot(robot, five)
    t = thesis_target()
    recorded = Target(t.amplitude_rad, t.phase_lag_rad, np.nan, np.nan, waveform=np.ones((8, 8)))
    with pytest.raises(InputError, match="whole waveform for 8 joints cannot be carried"):
        target_for_robot(robot, recorded)


def test_fit_refuses_a_target_it_cannot_carry_with_exit_2(tmp_path):
    (tmp_path / "five.csv").write_text(
        "joint,amplitude_rad,phase_lag_rad\n" + "".join(f"{j},0.1,0.5\n" for j in range(1, 6))
    )
    result = run(
        "fit", "--robot", "realistic-30", "--target", tmp_path / "five.csv",
        "--store", tmp_path / "s.sqlite",
    )  # fmt: skip
    assert result.returncode == 2, result.stderr
    assert "cannot be derived for robot 'realistic-30'" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr
    assert not (tmp_path / "s.sqlite").exists()


def test_fit_and_swim_score_the_30_segment_model_alike(tmp_path):
    """One rule, one error: the objective and the swim carry table 2.1 to the 29 joints the
    same way and give one set the same error; and `salamuscle fit` now runs on the model."""
    robot = morphology.preset("realistic-30")
    space = thesis_space("full", robot)
    unit = np.full((1, space.dimension), 0.5)
    params = space.decode(unit)
    # Fit and swim at one step must agree, even at a step coarser than the model's own
    # 0.25 ms (docs/engine.md, "Steps per preset"). The fit below searches at 0.125 ms: at
    # 0.5 ms random Full-box sets of this model oscillate at the step rate (joint rates of
    # 85-211 rad/s against 18-63 at 0.125 ms), and are scored as failed.
    objective = Objective(
        robot, space, thesis_target(), duration=1.5, transient=0.5, dt=5e-4, integrator="bdf2"
    )
    options = {"transient": 0.5, "animation": False}
    setup = prepare_swim(robot, params, 1.0, 1.5, 5e-4, **options, step_check=False)
    np.testing.assert_array_equal(setup.target.amplitude_rad, objective.target.amplitude_rad)
    assert setup.target.n_joints == 29
    _, swum, _ = simulate_swim(setup)
    assert np.isfinite(swum.error)
    assert swum.error == pytest.approx(objective.evaluate(unit).error[0], rel=1e-12)
    result = run(
        "fit", "--robot", "realistic-30", "--population", "2", "--iterations", "1",
        "--duration", "1.5", "--transient", "0.5", "--dt", "0.000125", "--integrator", "bdf2",
        "--store", tmp_path / "s.sqlite",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    with RunStore(tmp_path / "s.sqlite") as store:
        (record,) = store.runs()
        assert record.status == "done" and record.best_evaluation["error"] is not None
