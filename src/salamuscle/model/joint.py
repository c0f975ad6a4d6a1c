"""Joint geometry of the virtual muscles, and the w rescaling of thesis eq. 3.4.

Sign convention (seen from above, the head pointing forward): a joint angle theta > 0
(rad) means the body is bent concave to the left at that joint, i.e. the segment in
front is turned counter-clockwise relative to the one behind. The left muscle then lies on
the inner side of the bend and is the shorter one. A torque tau > 0 (N*m) acts to increase
theta, so a contracting left muscle bends the joint to the left.

Geometry (thesis fig. 3.24-3.25, eq. 3.1-3.2), with d the rest length of a muscle (the
distance between ribs, m) and r the joint width (rib length, m):

    l_left = d - r tan(theta/2),   l_right = d + r tan(theta/2),
    tau = (F_left - F_right) r / 2.

Muscle contraction velocities are positive when shortening (Geyer's sign), from the same
geometry: v_left = r/2 sec^2(theta/2) dtheta/dt. The thesis' torque keeps the arm r/2,
so the muscles' power F v exceeds the joint's tau dtheta/dt by sec^2(theta/2) (6.5 % at
0.5 rad, 18 % at 0.8 rad). The ``consistent`` moment arm r/2 sec^2(theta/2), the virtual
work of the same geometry, makes the two powers equal; the thesis' arm stays the default.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, vectorize
from numpy.typing import ArrayLike

from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.base.vecmath import ERROR_MODEL, FASTMATH
from salamuscle.model.muscle import V_MAX_PER_L_OPT, W_ANIMAL, muscle_force_kernel

ANGLE_RATIO = 0.32  # joint amplitude, real 16-vertebra over robot segmentation (thesis fig 3.22)
LENGTH_RATIO = 4.5 / 16.0  # segment length, real over robot, over the reference length
REAL_ANGLE_RANGE = (0.03, 0.19)  # rad, joint angles of the real segmentation (thesis 3.3.1)


# The geometry is written once, in the half-angle tangent t = tan(theta/2): the engine has
# it from the joint rotation's sine and cosine without a tangent call. The Python functions
# take scalars (the compiled kernels) and numpy arrays (the public functions) alike.
def _muscle_lengths(tan_half, d, r):
    # The left muscle is on the inner side of a bend to the left (theta > 0).
    return d - r * tan_half, d + r * tan_half


def _length_rate(tan_half, r):
    # dl_right/dtheta = -dl_left/dtheta = r/2 sec^2(theta/2) (m/rad), sec^2 = 1 + t^2.
    return 0.5 * r * (1.0 + tan_half * tan_half)


def _joint_torque(f_left, f_right, r):
    return 0.5 * r * (f_left - f_right)


def _moment_arm(tan_half, r, consistent):
    # The thesis' r/2, or the length rate r/2 sec^2(theta/2): tau = -sum F dl/dtheta.
    rate = 0.5 * r * (1.0 + tan_half * tan_half)
    return rate if consistent else 0.5 * r


_KERNEL = {"cache": True, "fastmath": FASTMATH, "error_model": ERROR_MODEL, "inline": "always"}
# Lengths (m) of the left and right muscle from tan(theta/2), the rest length d and the
# joint width r (m).
muscle_lengths_kernel = njit(**_KERNEL)(_muscle_lengths)
# The left muscle's shortening velocity per joint velocity (m/rad), the right's is minus it.
length_rate_kernel = njit(**_KERNEL)(_length_rate)
# tau = (F_left - F_right) r/2 (N*m).
joint_torque_kernel = njit(**_KERNEL)(_joint_torque)
# The arm (m) that multiplies F_left - F_right: r/2, or r/2 sec^2(theta/2) if ``consistent``.
moment_arm_kernel = njit(**_KERNEL)(_moment_arm)


def _muscle_joint_torque(theta, theta_dot, a_left, a_right, f_max, l_opt, r, d, w, v_rel):
    tan_half = math.tan(0.5 * theta)
    l_left, l_right = muscle_lengths_kernel(tan_half, d, r)
    v_left = length_rate_kernel(tan_half, r) * theta_dot
    f_left = muscle_force_kernel(a_left, l_left, v_left, f_max, l_opt, w, v_rel)
    f_right = muscle_force_kernel(a_right, l_right, -v_left, f_max, l_opt, w, v_rel)
    return joint_torque_kernel(f_left, f_right, r)


_muscle_joint_torque_ufunc = vectorize(cache=True)(_muscle_joint_torque)


def _angle(theta: ArrayLike) -> np.ndarray:
    theta = validation.finite("joint angle", theta, " rad")
    if (np.abs(theta) >= math.pi).any():
        bad = float(theta[np.abs(theta) >= math.pi].flat[0])
        raise InputError(f"joint angle must lie strictly between -pi and pi rad, got {bad:g} rad.")
    return theta


def length_rate(theta: ArrayLike, r: ArrayLike) -> np.ndarray:
    """dl_right/dtheta (m/rad) at joint angle ``theta`` (rad): r/2 sec^2(theta/2); the left
    muscle's is minus it."""
    return _length_rate(np.tan(0.5 * _angle(theta)), np.asarray(r, dtype=float))


def muscle_lengths(theta: ArrayLike, d: ArrayLike, r: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Lengths (m) of the left and right muscle at joint angle ``theta`` (rad)."""
    theta = _angle(theta)
    d = validation.positive("d", d, " m")
    r = validation.at_least("r", r, 0.0, " m")
    return _muscle_lengths(np.tan(0.5 * theta), d, r)


def muscle_velocities(
    theta: ArrayLike, theta_dot: ArrayLike, r: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """Shortening velocities (m/s, > 0 shortening) of the left and right muscle, analytic.

    v_left = r/2 sec^2(theta/2) dtheta/dt and v_right = -v_left: bending left shortens
    the left muscle.
    """
    theta = _angle(theta)
    theta_dot = validation.finite("joint angular velocity", theta_dot, " rad/s")
    r = validation.at_least("r", r, 0.0, " m")
    v_left = _length_rate(np.tan(0.5 * theta), r) * theta_dot
    return v_left, -v_left


def finite_difference_velocity(l_previous: ArrayLike, l: ArrayLike, dt: float) -> np.ndarray:
    """The thesis' muscle velocity (l_previous - l)/dt (m/s, > 0 shortening)."""
    dt = float(validation.positive("dt", dt, " s"))
    return (
        validation.finite("l_previous", l_previous, " m") - validation.finite("l", l, " m")
    ) / dt


def joint_torque(f_left: ArrayLike, f_right: ArrayLike, r: ArrayLike) -> np.ndarray:
    """Joint torque tau = (F_left - F_right) r/2 (N*m, > 0 bends the joint to the left)."""
    r = validation.at_least("r", r, 0.0, " m")
    return _joint_torque(
        validation.finite("f_left", f_left, " N"), validation.finite("f_right", f_right, " N"), r
    )


MOMENT_ARMS = ("thesis", "consistent")


def check_moment_arm(form: str) -> str:
    """``form`` if it names a moment arm (`MOMENT_ARMS`), else an `InputError`."""
    if form not in MOMENT_ARMS:
        raise InputError(f"moment arm must be one of {', '.join(MOMENT_ARMS)}, got {form!r}.")
    return form


def moment_arm(theta: ArrayLike, r: ArrayLike, form: str = "thesis") -> np.ndarray:
    """The arm (m) by which F_left - F_right makes the joint torque: the thesis' r/2, or
    the ``consistent`` r/2 sec^2(theta/2), for which muscle power equals joint power."""
    check_moment_arm(form)
    theta = _angle(theta)
    r = validation.at_least("r", r, 0.0, " m")
    return _moment_arm(np.tan(0.5 * theta), r, form == "consistent")


def muscle_joint_torque(
    theta: ArrayLike,
    theta_dot: ArrayLike,
    a_left: ArrayLike,
    a_right: ArrayLike,
    f_max: ArrayLike,
    l_opt: ArrayLike,
    r: ArrayLike,
    d: ArrayLike = 0.095,
    w: ArrayLike = W_ANIMAL,
    v_max_per_l_opt: ArrayLike = V_MAX_PER_L_OPT,
) -> np.ndarray:
    """Torque (N*m) of a joint's two Hill muscles from its angle (rad) and angular velocity.

    Both muscles share F_max (N), l_opt (m) and r (m); velocities are the analytic ones.
    """
    return _muscle_joint_torque_ufunc(
        _angle(theta),
        validation.finite("joint angular velocity", theta_dot, " rad/s"),
        validation.in_closed("left activation", a_left, 0.0, 1.0),
        validation.in_closed("right activation", a_right, 0.0, 1.0),
        validation.at_least("f_max", f_max, 0.0, " N"),
        validation.positive("l_opt", l_opt, " m"),
        validation.at_least("r", r, 0.0, " m"),
        validation.positive("d", d, " m"),
        validation.positive("w", w),
        validation.positive("v_max_per_l_opt", v_max_per_l_opt, " 1/s"),
    )


def w_rescaling_curve(
    real_angle: ArrayLike,
    angle_ratio: float = ANGLE_RATIO,
    length_ratio: float = LENGTH_RATIO,
    w_animal: float = W_ANIMAL,
    convention: str = "thesis",
) -> np.ndarray:
    """The robot's w that gives, at each real-segmentation joint angle (rad), the animal's force.

    The robot joint bends by theta_robot = real_angle/angle_ratio over segments
    1/length_ratio times longer. ``convention="thesis"`` reproduces the thesis' fig 3.27
    (w = w_animal tan(theta_real/2)/tan(theta_robot/2)/length_ratio, near 0.62);
    ``"strain"`` equates the normalised stretch (l - l_opt)/(l_opt w) of both muscles,
    w = w_animal tan(theta_robot/2)/tan(theta_real/2) length_ratio (near 0.50): see
    docs/model.md for why the two differ.
    """
    theta_real = validation.positive("real-segmentation angle", real_angle, " rad")
    k = float(validation.in_open("angle ratio", angle_ratio, 0.0, 1.0))
    q = float(validation.positive("segment-length ratio", length_ratio))
    w0 = float(validation.positive("w_animal", w_animal))
    factor = np.tan(0.5 * theta_real / k) / np.tan(0.5 * theta_real) * q
    if convention == "thesis":
        return w0 / factor
    if convention == "strain":
        return w0 * factor
    raise InputError(f"w rescaling convention must be 'thesis' or 'strain', got {convention!r}.")


def rescaled_w(
    angle_ratio: float = ANGLE_RATIO,
    length_ratio: float = LENGTH_RATIO,
    real_angle_range: tuple[float, float] = REAL_ANGLE_RANGE,
    w_animal: float = W_ANIMAL,
    convention: str = "thesis",
    samples: int = 161,
) -> float:
    """Mean of `w_rescaling_curve` over the real-segmentation angle range (thesis: 0.62)."""
    low, high = real_angle_range
    if not 0 < low < high:
        raise InputError(
            f"real-segmentation angle range must satisfy 0 < low < high, got ({low}, {high})."
        )
    angles = np.linspace(low, high, samples)
    return float(
        np.mean(w_rescaling_curve(angles, angle_ratio, length_ratio, w_animal, convention))
    )
