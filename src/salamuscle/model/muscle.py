"""Hill-type muscle in Geyer's form and Zajac's activation dynamics (thesis 3.2, MODEL.md 2).

Units are SI: lengths in m, forces in N, time in s. The contraction velocity ``v`` is in
m/s and positive when the muscle shortens (Geyer's sign). Activation ``a`` and
stimulation ``u`` are dimensionless, in [0, 1].

Each equation is written once, as a scalar Python function. `numba.njit` makes it a
kernel that compiled code (the engine, the robot controller) calls per muscle;
`numba.vectorize` makes it a numpy ufunc for arrays. The public functions below check
their parameters and then call the ufuncs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, vectorize
from numpy.typing import ArrayLike

from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.base.vecmath import ERROR_MODEL, FASTMATH, exp_nonpositive

# The compiled kernels run inside the engine's loops over SIMD lanes (see vecmath), inlined.
_KERNEL = {"cache": True, "fastmath": FASTMATH, "error_model": ERROR_MODEL, "inline": "always"}
C_FORCE_LENGTH = math.log(0.05)  # f_l = 0.05 at l = l_opt*(1 +- w)
K_CURVATURE = 5.0  # Hill curvature of the shortening branch
N_ECCENTRIC = 1.5  # f_v at a lengthening speed of v_max
ECCENTRIC_SLOPE = 7.56  # Geyer's constant on the lengthening branch
V_MAX_PER_L_OPT = 2.0  # 1/s: v_max = 2 l_opt/s for fish mixed muscle (thesis 3.2.2)
W_ANIMAL = 0.56  # width of the force-length curve for a real animal
B_ACTIVATION = 0.2  # ratio of deactivation to activation rate (Zajac)
T_ACTIVATION = 0.010  # s, activation time constant


def _passive_force(l, f_max, l_opt, w):
    if l <= l_opt:
        return 0.0
    x = (l - l_opt) / (l_opt * w)
    return f_max * x * x


def _force_length(l, l_opt, w):
    x = abs((l - l_opt) / (l_opt * w))
    return exp_nonpositive(C_FORCE_LENGTH * x * x * x)


def _force_velocity(v, v_max):
    # Faster shortening than v_max would make the curve negative: a muscle cannot push.
    if v >= v_max:
        return 0.0
    if v > 0.0:
        return (v_max - v) / (v_max + K_CURVATURE * v)
    return N_ECCENTRIC + (N_ECCENTRIC - 1.0) * (v_max + v) / (
        ECCENTRIC_SLOPE * K_CURVATURE * v - v_max
    )


passive_force_kernel = njit(**_KERNEL)(_passive_force)
force_length_kernel = njit(**_KERNEL)(_force_length)
force_velocity_kernel = njit(**_KERNEL)(_force_velocity)


def _passive_force_slope(l, f_max, l_opt, w):
    # dF_pe/dl (N/m).
    if l <= l_opt:
        return 0.0
    width = l_opt * w
    return 2.0 * f_max * (l - l_opt) / (width * width)


def _force_length_log_slope(l, l_opt, w):
    # d ln(f_l)/dl (1/m) = 3 c |x| x / (l_opt w), x = (l - l_opt)/(l_opt w).
    x = (l - l_opt) / (l_opt * w)
    return 3.0 * C_FORCE_LENGTH * x * abs(x) / (l_opt * w)


def _force_velocity_slope(v, v_max):
    # df_v/dv (s/m), the branch of the side v is on (v = 0 belongs to lengthening). Each
    # branch's numerator and denominator are chosen first: one division, not one per
    # branch (the engine's lanes compute every branch of a select).
    shortening = v > 0.0
    eccentric = ECCENTRIC_SLOPE * K_CURVATURE * v - v_max
    root = v_max + K_CURVATURE * v if shortening else eccentric
    numerator = (
        -v_max * (1.0 + K_CURVATURE)
        if shortening
        else -(N_ECCENTRIC - 1.0) * v_max * (1.0 + ECCENTRIC_SLOPE * K_CURVATURE)
    )
    numerator = 0.0 if v >= v_max else numerator
    return numerator / (root * root)


passive_force_slope_kernel = njit(**_KERNEL)(_passive_force_slope)
force_length_log_slope_kernel = njit(**_KERNEL)(_force_length_log_slope)
force_velocity_slope_kernel = njit(**_KERNEL)(_force_velocity_slope)


def _linearisation_slope(v, v_other, v_max):
    # df_v/dv (s/m) for the engine's linearly implicit step: the steeper of the slope at
    # v_other and, at v, the tangent where v shortens below v_max, else the chord from v
    # to the kink at v = 0, (f_v(v) - 1) / v. The lengthening branch is flat a few
    # hundredths of v_max from the kink (its slope falls 8-fold by 0.05 v_max) and the
    # curve is flat past v_max, so a tangent there sees no damping and the step can jump
    # over the kink (docs/engine.md, "The chord to the kink"). On the lengthening branch
    # the chord is (N - 1)(1 + 7.56 K) / (7.56 K v - v_max), the tangent times
    # 1 + 7.56 K |v| / v_max: always the steeper. Past v_max it is -1/v.
    shortening = v > 0.0
    fast = v >= v_max
    root = v_max + K_CURVATURE * v
    numerator = -v_max * (1.0 + K_CURVATURE)
    denominator = root * root
    eccentric = (N_ECCENTRIC - 1.0) * (1.0 + ECCENTRIC_SLOPE * K_CURVATURE)
    numerator = numerator if shortening else eccentric
    denominator = denominator if shortening else ECCENTRIC_SLOPE * K_CURVATURE * v - v_max
    numerator = -1.0 if fast else numerator
    denominator = v if fast else denominator
    at_v = numerator / denominator
    other = force_velocity_slope_kernel(v_other, v_max)
    # Both are <= 0: the steeper is the smaller.
    return at_v if at_v < other else other


linearisation_slope_kernel = njit(**_KERNEL)(_linearisation_slope)


def _muscle_forces(a, l, v, f_max, l_opt, w, v_max_per_l_opt):
    # (F_ce, F_pe in N, dF/dl in N/m, f_max a f_l in N, v_max in m/s) of one muscle. A
    # muscle whose geometric length is not positive (a joint bent so far that
    # r tan(theta/2) >= d) has no fibres left to act: it is slack, with no force, stiffness
    # or damping. The formulas alone would go on with f_l of a negative length (3e-6 at
    # l = 0 for the robot's w).
    present = 1.0 if l > 0.0 else 0.0
    v_max = v_max_per_l_opt * l_opt
    fl = force_length_kernel(l, l_opt, w)
    fv = force_velocity_kernel(v, v_max)
    f_ce = present * f_max * a * fl * fv
    f_pe = passive_force_kernel(l, f_max, l_opt, w)  # zero below l_opt > 0 already
    # f_l' = f_l (ln f_l)': one exponential per muscle and step.
    dfdl = f_ce * force_length_log_slope_kernel(l, l_opt, w) + passive_force_slope_kernel(
        l, f_max, l_opt, w
    )
    return f_ce, f_pe, dfdl, present * f_max * a * fl, v_max


muscle_forces_kernel = njit(**_KERNEL)(_muscle_forces)


def _muscle_state_steeper(a, l, v, v_other, f_max, l_opt, w, v_max_per_l_opt):
    f_ce, f_pe, dfdl, f_iso, v_max = muscle_forces_kernel(a, l, v, f_max, l_opt, w, v_max_per_l_opt)
    return f_ce, f_pe, dfdl, f_iso * linearisation_slope_kernel(v, v_other, v_max)


def _muscle_state(a, l, v, f_max, l_opt, w, v_max_per_l_opt):
    f_ce, f_pe, dfdl, f_iso, v_max = muscle_forces_kernel(a, l, v, f_max, l_opt, w, v_max_per_l_opt)
    return f_ce, f_pe, dfdl, f_iso * force_velocity_slope_kernel(v, v_max)


# (F_ce, F_pe in N, dF/dl in N/m, dF/dv in N*s/m) of one muscle at (a, l, v), with dF/dv
# `_linearisation_slope`'s: the engine's implicit step linearises with it.
muscle_state_steeper_kernel = njit(**_KERNEL)(_muscle_state_steeper)
# The same with the curve's own tangent at v, for the public forces and the tendon's
# Newton balance (the robot's implicit law linearises as the engine does).
muscle_state_kernel = njit(**_KERNEL)(_muscle_state)


def _contractile_force(a, l, v, f_max, l_opt, w, v_max_per_l_opt):
    return muscle_state_kernel(a, l, v, f_max, l_opt, w, v_max_per_l_opt)[0]


contractile_force_kernel = njit(**_KERNEL)(_contractile_force)


def _muscle_force(a, l, v, f_max, l_opt, w, v_max_per_l_opt):
    f_ce, f_pe, _, _ = muscle_state_kernel(a, l, v, f_max, l_opt, w, v_max_per_l_opt)
    return f_ce + f_pe


muscle_force_kernel = njit(**_KERNEL)(_muscle_force)


def _activation_step_exact(a, u, dt, b, t_act):
    # u is held over the step, so the linear ODE has a closed-form solution.
    rate = (b + (1.0 - b) * u) / t_act
    a_inf = u / (b + (1.0 - b) * u)
    return a_inf + (a - a_inf) * exp_nonpositive(-rate * dt)


def _activation_step_euler(a, u, dt, b, t_act):
    return a + dt * (u - (b + (1.0 - b) * u) * a) / t_act


activation_step_exact_kernel = njit(**_KERNEL)(_activation_step_exact)
activation_step_euler_kernel = njit(**_KERNEL)(_activation_step_euler)

_passive_force_ufunc = vectorize(cache=True)(_passive_force)
_force_length_ufunc = vectorize(cache=True)(_force_length)
_force_velocity_ufunc = vectorize(cache=True)(_force_velocity)
_contractile_force_ufunc = vectorize(cache=True)(_contractile_force)
_muscle_force_ufunc = vectorize(cache=True)(_muscle_force)
_activation_exact_ufunc = vectorize(cache=True)(_activation_step_exact)
_activation_euler_ufunc = vectorize(cache=True)(_activation_step_euler)


def _shape(l_opt: ArrayLike, w: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    return validation.positive("l_opt", l_opt, " m"), validation.positive("w", w)


def _as_floats(name: str, value: ArrayLike, unit: str = "") -> np.ndarray:
    return validation.finite(name, value, unit)


def passive_force(l: ArrayLike, f_max: ArrayLike, l_opt: ArrayLike, w: ArrayLike = W_ANIMAL):
    """Parallel elastic force F_pe = F_max ((l - l_opt)/(l_opt w))^2 for l > l_opt, else 0 (N)."""
    l_opt, w = _shape(l_opt, w)
    f_max = validation.at_least("f_max", f_max, 0.0, " N")
    return _passive_force_ufunc(_as_floats("l", l, " m"), f_max, l_opt, w)


def force_length(l: ArrayLike, l_opt: ArrayLike, w: ArrayLike = W_ANIMAL):
    """Force-length factor f_l = exp(c |(l - l_opt)/(l_opt w)|^3), c = ln 0.05 (1)."""
    l_opt, w = _shape(l_opt, w)
    return _force_length_ufunc(_as_floats("l", l, " m"), l_opt, w)


def force_velocity(v: ArrayLike, v_max: ArrayLike):
    """Force-velocity factor f_v (1); ``v`` > 0 shortening, ``v_max`` > 0 in m/s.

    Shortening: (v_max - v)/(v_max + K v), floored at 0 beyond v_max. Lengthening:
    N + (N - 1)(v_max + v)/(7.56 K v - v_max), rising from 1 at v = 0 to N at v = -v_max.
    """
    v_max = validation.positive("v_max", v_max, " m/s")
    return _force_velocity_ufunc(_as_floats("v", v, " m/s"), v_max)


def contractile_force(
    a: ArrayLike,
    l: ArrayLike,
    v: ArrayLike,
    f_max: ArrayLike,
    l_opt: ArrayLike,
    w: ArrayLike = W_ANIMAL,
    v_max_per_l_opt: ArrayLike = V_MAX_PER_L_OPT,
):
    """Contractile element force F_ce = F_max a f_l(l) f_v(v), v_max = v_max_per_l_opt*l_opt (N);
    zero for a length l <= 0 (the muscle is slack)."""
    args = _checked(a, l, v, f_max, l_opt, w, v_max_per_l_opt)
    return _contractile_force_ufunc(*args)


def muscle_force(
    a: ArrayLike,
    l: ArrayLike,
    v: ArrayLike,
    f_max: ArrayLike,
    l_opt: ArrayLike,
    w: ArrayLike = W_ANIMAL,
    v_max_per_l_opt: ArrayLike = V_MAX_PER_L_OPT,
):
    """Total muscle force F = F_ce + F_pe (N), >= 0 for activations in [0, 1]; zero for a
    length l <= 0 (the muscle is slack)."""
    args = _checked(a, l, v, f_max, l_opt, w, v_max_per_l_opt)
    return _muscle_force_ufunc(*args)


def _checked(a, l, v, f_max, l_opt, w, v_max_per_l_opt):
    l_opt, w = _shape(l_opt, w)
    return (
        validation.in_closed("activation", a, 0.0, 1.0),
        _as_floats("l", l, " m"),
        _as_floats("v", v, " m/s"),
        validation.at_least("f_max", f_max, 0.0, " N"),
        l_opt,
        w,
        validation.positive("v_max_per_l_opt", v_max_per_l_opt, " 1/s"),
    )


def activation_step(
    a: ArrayLike,
    u: ArrayLike,
    dt: float,
    method: str = "exact",
    b: float = B_ACTIVATION,
    t_act: float = T_ACTIVATION,
):
    """Advance activation over one step of ``dt`` s with the stimulation ``u`` held.

    Zajac: da/dt = (u - (B + (1 - B) u) a)/T_act. ``method="exact"`` integrates the
    step in closed form (stable at any dt); ``"euler"`` is explicit Euler, stable only for
    dt < 2 T_act/(B + (1 - B) u), as the robot's controller was (thesis fig 5.1).
    """
    step = _activation_ufunc(method)
    validation.positive("dt", dt, " s")
    validation.in_open("B", b, 0.0, 1.0)
    validation.positive("T_act", t_act, " s")
    u = validation.in_closed("stimulation", u, 0.0, 1.0)
    return step(_as_floats("activation", a), u, dt, b, t_act)


def activation_response(
    u: ArrayLike,
    dt: float,
    a0: float = 0.0,
    method: str = "exact",
    b: float = B_ACTIVATION,
    t_act: float = T_ACTIVATION,
) -> np.ndarray:
    """Activation after each step of a stimulation series ``u`` (first axis is time).

    Returns an array shaped like ``u``: entry k is the activation at time (k + 1) dt.
    """
    _activation_ufunc(method)
    validation.positive("dt", dt, " s")
    validation.in_open("B", b, 0.0, 1.0)
    validation.positive("T_act", t_act, " s")
    u = validation.in_closed("stimulation", u, 0.0, 1.0)
    series = u.reshape(u.shape[0], -1)
    a = np.broadcast_to(validation.finite("a0", a0), series.shape[1:]).astype(float)
    return _activation_series(series, a, dt, method == "euler", b, t_act).reshape(u.shape)


@njit(cache=True)
def _activation_series(u, a0, dt, euler, b, t_act):
    out = np.empty_like(u)
    a = a0.copy()
    for k in range(u.shape[0]):
        for i in range(u.shape[1]):
            if euler:
                a[i] = activation_step_euler_kernel(a[i], u[k, i], dt, b, t_act)
            else:
                a[i] = activation_step_exact_kernel(a[i], u[k, i], dt, b, t_act)
            out[k, i] = a[i]
    return out


def _activation_ufunc(method: str):
    if method == "exact":
        return _activation_exact_ufunc
    if method == "euler":
        return _activation_euler_ufunc
    raise InputError(f"activation method must be 'exact' or 'euler', got {method!r}.")


def euler_stability_limit(u: float, b: float = B_ACTIVATION, t_act: float = T_ACTIVATION) -> float:
    """Largest step (s) for which explicit Euler activation does not diverge at stimulation u."""
    return 2.0 * t_act / (b + (1.0 - b) * u)
