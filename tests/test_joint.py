"""Joint geometry: sign conventions, analytic velocities, torque, the w rescaling."""

import numpy as np
import pytest

from salamuscle import InputError
from salamuscle.model import joint

D, R = 0.095, 0.095


def test_bending_left_shortens_the_left_muscle():
    l_left, l_right = joint.muscle_lengths(0.4, D, R)
    assert l_left < D < l_right
    assert l_left == pytest.approx(D - R * np.tan(0.2))
    assert l_left + l_right == pytest.approx(2 * D)


def test_contracting_left_muscle_bends_the_joint_left():
    tau = joint.muscle_joint_torque(0.0, 0.0, a_left=1.0, a_right=0.0, f_max=30.0, l_opt=0.095, r=R)
    assert tau > 0
    assert tau == pytest.approx(30.0 * R / 2)
    mirrored = joint.muscle_joint_torque(0.0, 0.0, 0.0, 1.0, 30.0, 0.095, R)
    assert mirrored == pytest.approx(-tau)


def test_torque_formula():
    assert joint.joint_torque(10.0, 4.0, 0.1) == pytest.approx(0.3)


def test_analytic_velocity_is_the_derivative_of_length():
    theta, omega, h = 0.7, 2.5, 1e-6
    v_left, v_right = joint.muscle_velocities(theta, omega, R)
    l_before = joint.muscle_lengths(theta - h * omega, D, R)
    l_after = joint.muscle_lengths(theta + h * omega, D, R)
    # Shortening velocity is minus the rate of change of length.
    assert v_left == pytest.approx(-(l_after[0] - l_before[0]) / (2 * h), rel=1e-7)
    assert v_right == pytest.approx(-(l_after[1] - l_before[1]) / (2 * h), rel=1e-7)
    assert v_left > 0  # bending further left shortens the left muscle


def test_finite_difference_velocity_converges_to_the_analytic_one():
    theta, omega = 0.3, 1.0
    analytic, _ = joint.muscle_velocities(theta, omega, R)
    errors = []
    for dt in (1e-2, 1e-3):
        l_prev, _ = joint.muscle_lengths(theta - omega * dt, D, R)
        l_now, _ = joint.muscle_lengths(theta, D, R)
        errors.append(abs(joint.finite_difference_velocity(l_prev, l_now, dt) - analytic))
    assert errors[1] < errors[0] / 5  # first order


def test_thesis_w_and_strain_matched_w():
    # The thesis' eq. 3.4 as evaluated (fig 3.27): near 0.62.
    assert joint.rescaled_w() == pytest.approx(0.62, abs=0.015)
    # Equal normalised stretch, checked from the geometry itself at one angle.
    theta_real = 0.1
    w_strain = joint.w_rescaling_curve(theta_real, convention="strain")
    d_real = D * 4.5 / 16
    l_real, _ = joint.muscle_lengths(theta_real, d_real, R)
    l_robot, _ = joint.muscle_lengths(theta_real / 0.32, D, R)
    stretch_real = (d_real - l_real) / (d_real * 0.56)
    stretch_robot = (D - l_robot) / (D * w_strain)
    assert stretch_robot == pytest.approx(stretch_real)
    # The two conventions are reciprocal corrections of the animal's w.
    w_thesis = joint.w_rescaling_curve(theta_real)
    assert w_thesis * w_strain == pytest.approx(0.56**2)


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: joint.muscle_lengths(np.pi, D, R), "joint angle"),
        (lambda: joint.muscle_lengths(0.1, D, -0.01), "r"),
        (lambda: joint.muscle_joint_torque(0.1, 0.0, 0.5, 0.5, -3.0, 0.095, R), "f_max"),
        (lambda: joint.rescaled_w(angle_ratio=1.5), "angle ratio"),
        (lambda: joint.w_rescaling_curve(0.1, convention="x"), "convention"),
    ],
)
def test_bad_input(call, field):
    with pytest.raises(InputError, match=field):
        call()


def test_consistent_moment_arm_is_the_length_rate():
    theta = np.array([-0.8, -0.5, 0.0, 0.5, 0.8])
    r = 0.1
    assert joint.moment_arm(theta, r) == pytest.approx(np.full(5, 0.05))
    consistent = joint.moment_arm(theta, r, "consistent")
    assert consistent == pytest.approx(0.05 / np.cos(theta / 2) ** 2)
    # sec^2(theta/2): 6.5 % more at 0.5 rad, 18 % at 0.8 rad.
    assert consistent[3] / 0.05 == pytest.approx(1.0652, abs=1e-4)
    assert consistent[4] / 0.05 == pytest.approx(1.1788, abs=1e-4)
    with pytest.raises(InputError, match="moment arm"):
        joint.moment_arm(0.1, r, "lever")


@pytest.mark.parametrize("form", ["thesis", "consistent"])
def test_muscle_power_against_joint_power(form):
    """Where muscles alone drive a joint, sum F v = tau theta' with the consistent arm; with
    the thesis' r/2 the muscles' power is sec^2(theta/2) times the joint's."""
    from salamuscle.model import morphology
    from salamuscle.simulate import simulate

    robot = morphology.preset("salamander")
    traj = simulate(robot, duration=3.0, moment_arm=form, record_interval=0.01)
    assert traj.inputs.moment_arm == form
    na = robot.n_joints
    theta = traj.joint_angles[0, :, :na]
    inside = np.abs(theta) < np.pi / 2  # no stop torque
    muscle = (traj.muscle_force[0] * traj.muscle_velocity[0]).sum(axis=2)
    joint_power = traj.joint_torque[0, :, :na] * traj.joint_velocities[0, :, :na]
    ratio = 1.0 / np.cos(theta / 2) ** 2 if form == "thesis" else np.ones_like(theta)
    moving = inside & (np.abs(joint_power) > 1e-3)
    assert moving.sum() > 100
    assert muscle[moving] == pytest.approx((ratio * joint_power)[moving], rel=1e-9)
