"""The Hill muscle and activation against analytic values (MODEL.md section 2)."""

import math

import numpy as np
import pytest
from conftest import ANGLE, ANGULAR_VELOCITY, F_MAX, L_OPT, MOMENT_ARM, UNIT, W
from hypothesis import given, settings

from salamuscle import InputError
from salamuscle.model import joint, muscle

L_OPT_0 = 0.095
V_MAX = 2 * L_OPT_0


@pytest.mark.parametrize("w", [0.56, 0.62])
def test_force_length_is_5_percent_at_l_opt_times_one_plus_minus_w(w):
    l = L_OPT_0 * np.array([1 - w, 1.0, 1 + w])
    np.testing.assert_allclose(muscle.force_length(l, L_OPT_0, w), [0.05, 1.0, 0.05], rtol=1e-12)


def test_force_length_cubic_exponent():
    x = 0.5  # half-way to the 5 % point
    l = L_OPT_0 * (1 + x * 0.56)
    assert muscle.force_length(l, L_OPT_0, 0.56) == pytest.approx(0.05 ** (x**3))


@pytest.mark.parametrize(
    ("v", "expected"),
    [(0.0, 1.0), (V_MAX / 4, 1 / 3), (-V_MAX / 4, 1.464115), (-V_MAX, 1.5), (V_MAX, 0.0)],
)
def test_force_velocity_reference_points(v, expected):
    assert muscle.force_velocity(v, V_MAX) == pytest.approx(expected, abs=1e-6)


def test_force_velocity_slopes_at_zero():
    # Shortening slope (1 + K)/v_max; lengthening slope 3.2x steeper (MODEL.md section 8).
    h = 1e-9 * V_MAX
    up = (muscle.force_velocity(h, V_MAX) - 1.0) / h
    down = (1.0 - muscle.force_velocity(-h, V_MAX)) / h
    assert up == pytest.approx(-6 / V_MAX, rel=1e-5)
    assert down == pytest.approx(-0.5 * (1 + 7.56 * 5) / V_MAX, rel=1e-5)


def test_passive_force():
    assert muscle.passive_force(L_OPT_0 * 0.9, 30.0, L_OPT_0, 0.56) == 0.0
    l = L_OPT_0 * (1 + 0.56)
    assert muscle.passive_force(l, 30.0, L_OPT_0, 0.56) == pytest.approx(30.0)
    assert muscle.passive_force(L_OPT_0 * 1.28, 30.0, L_OPT_0, 0.56) == pytest.approx(7.5)


def test_total_force_is_contractile_plus_passive():
    a, l, v = 0.7, 0.11, -0.05
    f = muscle.muscle_force(a, l, v, 40.0, L_OPT_0, 0.62)
    expected = 40.0 * a * muscle.force_length(l, L_OPT_0, 0.62) * muscle.force_velocity(
        v, V_MAX
    ) + muscle.passive_force(l, 40.0, L_OPT_0, 0.62)
    assert f == pytest.approx(expected)


def test_activation_step_responses():
    a_up = muscle.activation_step(0.0, 1.0, 0.010)
    a_down = muscle.activation_response(np.zeros(5), 0.010, a0=1.0)[-1]
    assert a_up == pytest.approx(0.6321, abs=1e-4)
    assert a_down == pytest.approx(0.3679, abs=1e-4)


def test_exact_update_does_not_depend_on_the_step():
    coarse = muscle.activation_response(np.full(10, 0.8), 0.01)[-1]
    fine = muscle.activation_response(np.full(1000, 0.8), 0.0001)[-1]
    assert coarse == pytest.approx(fine, rel=1e-12)
    # ... and it tends to the analytic fixed point u/(B + (1 - B) u).
    assert coarse == pytest.approx(0.8 / 0.84 * (1 - math.exp(-0.84 * 10)), rel=1e-12)


@pytest.mark.parametrize("dt", [0.010, 0.030])
def test_euler_stable_at_10_ms_not_at_30_ms_exact_stable_at_both(dt):
    u = np.full(200, 0.8)
    euler = muscle.activation_response(u, dt, method="euler")
    exact = muscle.activation_response(u, dt, method="exact")
    assert np.all((exact >= 0) & (exact <= 1))
    assert exact[-1] == pytest.approx(0.8 / 0.84, rel=1e-9)
    if dt < muscle.euler_stability_limit(0.8):
        assert abs(euler[-1] - 0.8 / 0.84) < 1e-9
    else:
        assert abs(euler[-1]) > 1e6
    assert muscle.euler_stability_limit(0.8) == pytest.approx(0.0238, abs=1e-4)


def test_rescaled_w_near_0_62():
    assert joint.rescaled_w() == pytest.approx(0.62, abs=0.015)


# The first example compiles numba kernels: no per-example deadline.
@settings(deadline=None, max_examples=200)
@given(
    f_max=F_MAX,
    l_opt=L_OPT,
    r=MOMENT_ARM,
    theta=ANGLE,
    omega=ANGULAR_VELOCITY,
    a_left=UNIT,
    a_right=UNIT,
    w=W,
)
def test_forces_and_torques_finite_over_the_full_box(
    f_max, l_opt, r, theta, omega, a_left, a_right, w
):
    l_left, l_right = joint.muscle_lengths(theta, 0.095, r)
    v_left, v_right = joint.muscle_velocities(theta, omega, r)
    for a, l, v in ((a_left, l_left, v_left), (a_right, l_right, v_right)):
        f = muscle.muscle_force(a, l, v, f_max, l_opt, w)
        assert np.isfinite(f) and f >= 0
    tau = joint.muscle_joint_torque(theta, omega, a_left, a_right, f_max, l_opt, r, w=w)
    assert np.isfinite(tau)


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: muscle.muscle_force(0.5, 0.1, 0.0, -1.0, 0.095), "f_max"),
        (lambda: muscle.muscle_force(0.5, 0.1, 0.0, 30.0, 0.0), "l_opt"),
        (lambda: muscle.force_length(0.1, -0.095), "l_opt"),
        (lambda: muscle.muscle_force(float("nan"), 0.1, 0.0, 30.0, 0.095), "activation"),
        (lambda: muscle.muscle_force(1.5, 0.1, 0.0, 30.0, 0.095), "activation"),
        (lambda: muscle.activation_step(0.0, 0.5, 0.01, method="rk4"), "method"),
    ],
)
def test_bad_parameters_name_the_field(call, field):
    with pytest.raises(InputError, match=field):
        call()
