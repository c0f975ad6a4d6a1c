"""Planar articulated-body dynamics of swimming chains, a block of particles at a time (numba).

Reduced coordinates: the head's snout-tip position (x, y) and heading phi0 in the world,
and the joint angles theta_j. Link i's frame sits at its front end, x along the body
(forward), y to its left; theta_j = phi_{j-1} - phi_j, so theta > 0 bends the body concave
to the left. Spatial vectors are planar (omega, v_x, v_y), Featherstone's convention; the
head's velocity is kept in its own frame, where its spatial acceleration is the time
derivative of its velocity components.

Featherstone's articulated-body algorithm solves (M + diag(h d + h^2 k)) qdd = f - h k qd
in O(n), which is one linearly implicit Euler step for the joint-local damping d and
stiffness k of muscles and springs: their stiffness would otherwise force steps far below
a millisecond. Joints flagged as prescribed follow a given acceleration (hybrid dynamics)
and report the torque that motion takes.

The state of a block of `BLOCK` particles lies in one arena (`salamuscle.engine.lanes`),
whose innermost loops run over lanes. The engine's solve works in an array of its own in
single precision (`SOLVE_REAL`): twice the lanes per instruction, and accelerations within
about 1e-5 of the largest of the float64 solve's, far below what the step itself changes
(docs/engine.md, "The solve in single precision"); `generalized_accelerations` solves in
float64.

Link data columns (`LINK_*`): length, distance of the centre of mass behind the front end,
mass along and across the link (water's added mass included), rotational inertia about the
centre of mass, normal and tangential drag factors 1/2 rho C A, and the factor of the
reactive (Lighthill) force at the link's trailing end (kg/m; only the last link's is used).
"""

import math

import numpy as np
from numba import njit

from salamuscle.base.vecmath import ERROR_MODEL, FASTMATH, sin_cos
from salamuscle.engine.lanes import (
    BASE_ACC,
    BLOCK,
    LANES,
    QDD_PRESCRIBED,
    ROT_COS,
    ROT_SIN,
    SOLVE_REAL,
    TAU_OUT,
    TH_EVAL,
    THD_EVAL,
    THETADD,
    VB_EVAL,
    W_A,
    W_ARMATURE,
    W_C,
    W_COS,
    W_D,
    W_IA,
    W_PA,
    W_SIN,
    W_SMALL_U,
    W_TAU,
    W_U,
    W_V,
    WORK_ROWS,
    at,
    new_arena,
    work_at,
)

LINK_LENGTH, LINK_COM, LINK_MASS_X, LINK_MASS_Y, LINK_INERTIA, LINK_DRAG_N, LINK_DRAG_T = range(7)
LINK_REACTIVE = 7
LINK_COLUMNS = 8
# Three-point Gauss-Legendre rule on [0, 1] for the normal drag along a link: exact for the
# quadratic profile vn(s) |vn(s)| where vn keeps its sign. Written out, not looped, so that
# the loop over lanes around it is the innermost loop.
GAUSS_S0, GAUSS_S1, GAUSS_S2 = 0.5 - 0.5 * math.sqrt(0.6), 0.5, 0.5 + 0.5 * math.sqrt(0.6)
GAUSS_W0, GAUSS_W1, GAUSS_W2 = 5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def joint_rotations(arena, n_joints):
    """cos and sin of each child link's rotation relative to its parent (-theta), from the
    evaluated angles (row `TH_EVAL`), per lane (`ROT_COS`, `ROT_SIN`)."""
    for i in range(1, n_joints + 1):
        for b in range(LANES):
            s, c = sin_cos(arena[at(i, TH_EVAL) + b])
            arena[at(i, ROT_COS) + b] = c
            arena[at(i, ROT_SIN) + b] = -s


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def _normal_drag_point(vy, w, length, lam_n, s_frac, weight):
    """Normal drag force (N) at one quadrature point and its moment about the front end."""
    s = s_frac * length
    vn = vy - w * s
    force = -lam_n * weight * vn * abs(vn)
    return force, -s * force


def _articulated_body_solve(real):
    """`accelerations` with every operation in ``real`` (np.float32 or np.float64), the
    type of the work array it is given: numba types a Python float as float64 and computes
    a mixed expression in double, so every constant is a ``real`` and every value from the
    links or the arena is converted as it is loaded."""
    zero, one, half = real(0.0), real(1.0), real(0.5)
    s0, s1, s2 = real(GAUSS_S0), real(GAUSS_S1), real(GAUSS_S2)
    w0, w1, w2 = real(GAUSS_W0), real(GAUSS_W1), real(GAUSS_W2)

    @njit(inline="always", fastmath=FASTMATH, error_model=ERROR_MODEL)
    def inward_link(arena, work, i, j, b, length, fixed):
        # Lane b of the inward pass: link i's articulated inertia and bias force into its
        # parent j's.
        a00 = work[work_at(i, W_IA) + b]
        a01 = work[work_at(i, W_IA + 1) + b]
        a02 = work[work_at(i, W_IA + 2) + b]
        a11 = work[work_at(i, W_IA + 3) + b]
        a12 = work[work_at(i, W_IA + 4) + b]
        a22 = work[work_at(i, W_IA + 5) + b]
        c1 = work[work_at(i, W_C) + b]
        c2 = work[work_at(i, W_C + 1) + b]
        pa0 = work[work_at(i, W_PA) + b]
        # A free joint: D = S^T IA S + armature, U = IA S, u = tau - S^T pA. A
        # prescribed one passes the whole inertia on, with its known acceleration:
        # the same formulas with 1/D = 0 and the acceleration's bias term instead.
        d = a00 + work[work_at(i, W_ARMATURE) + b]
        inv_d = zero if fixed else one / d
        u = work[work_at(i, W_TAU) + b] + pa0
        work[work_at(i, W_D) + b] = d
        work[work_at(i, W_SMALL_U) + b] = u
        u0, u1, u2 = -a00, -a01, -a02
        work[work_at(i, W_U) + b] = u0
        work[work_at(i, W_U + 1) + b] = u1
        work[work_at(i, W_U + 2) + b] = u2
        s_acc = -real(arena[at(i, QDD_PRESCRIBED) + b]) if fixed else zero
        r00 = a00 - u0 * u0 * inv_d
        r01 = a01 - u0 * u1 * inv_d
        r02 = a02 - u0 * u2 * inv_d
        r11 = a11 - u1 * u1 * inv_d
        r12 = a12 - u1 * u2 * inv_d
        r22 = a22 - u2 * u2 * inv_d
        pa1 = work[work_at(i, W_PA + 1) + b]
        pa2 = work[work_at(i, W_PA + 2) + b]
        p0 = pa0 + u0 * u * inv_d + a00 * s_acc + r01 * c1 + r02 * c2
        p1 = pa1 + u1 * u * inv_d + a01 * s_acc + r11 * c1 + r12 * c2
        p2 = pa2 + u2 * u * inv_d + a02 * s_acc + r12 * c1 + r22 * c2
        # Parent += X^T Ia X and X^T pa, X = [[1, 0, 0], [b1, ca, sa], [b2, -sa, ca]].
        ca = work[work_at(i, W_COS) + b]
        sa = work[work_at(i, W_SIN) + b]
        b1 = -length * sa
        b2 = -length * ca
        q00 = r00 + r01 * b1 + r02 * b2
        q10 = r01 + r11 * b1 + r12 * b2
        q20 = r02 + r12 * b1 + r22 * b2
        q01 = r01 * ca - r02 * sa
        q11 = r11 * ca - r12 * sa
        q21 = r12 * ca - r22 * sa
        q02 = r01 * sa + r02 * ca
        q12 = r11 * sa + r12 * ca
        q22 = r12 * sa + r22 * ca
        work[work_at(j, W_IA) + b] += q00 + b1 * q10 + b2 * q20
        work[work_at(j, W_IA + 1) + b] += q01 + b1 * q11 + b2 * q21
        work[work_at(j, W_IA + 2) + b] += q02 + b1 * q12 + b2 * q22
        work[work_at(j, W_IA + 3) + b] += ca * q11 - sa * q21
        work[work_at(j, W_IA + 4) + b] += ca * q12 - sa * q22
        work[work_at(j, W_IA + 5) + b] += sa * q12 + ca * q22
        fx = ca * p1 - sa * p2
        fy = sa * p1 + ca * p2
        work[work_at(j, W_PA) + b] += p0 - length * fy
        work[work_at(j, W_PA + 1) + b] += fx
        work[work_at(j, W_PA + 2) + b] += fy

    @njit(inline="always", fastmath=FASTMATH, error_model=ERROR_MODEL)
    def outward_link(arena, work, i, j, b, length, fixed):
        # Lane b of the outward pass: joint i's acceleration and link i's, from link j's.
        ca = work[work_at(i, W_COS) + b]
        sa = work[work_at(i, W_SIN) + b]
        a0 = work[work_at(j, W_A) + b]
        tx = work[work_at(j, W_A + 1) + b]
        ty = work[work_at(j, W_A + 2) + b] - a0 * length
        a_x = ca * tx + sa * ty + work[work_at(i, W_C) + b]
        a_y = -sa * tx + ca * ty + work[work_at(i, W_C + 1) + b]
        ua = (
            work[work_at(i, W_U) + b] * a0
            + work[work_at(i, W_U + 1) + b] * a_x
            + work[work_at(i, W_U + 2) + b] * a_y
        )
        qdd_free = (work[work_at(i, W_SMALL_U) + b] - ua) / work[work_at(i, W_D) + b]
        qdd = real(arena[at(i, QDD_PRESCRIBED) + b]) if fixed else qdd_free
        a_w = a0 - qdd
        if fixed:  # the torque across it: S^T (IA a + pA) of the subtree behind it
            arena[at(i, TAU_OUT) + b] = -(
                work[work_at(i, W_PA) + b]
                + work[work_at(i, W_IA) + b] * a_w
                + work[work_at(i, W_IA + 1) + b] * a_x
                + work[work_at(i, W_IA + 2) + b] * a_y
            )
        # A prescribed acceleration passes through unrounded.
        arena[at(i, THETADD) + b] = arena[at(i, QDD_PRESCRIBED) + b] if fixed else qdd_free
        work[work_at(i, W_A) + b] = a_w
        work[work_at(i, W_A + 1) + b] = a_x
        work[work_at(i, W_A + 2) + b] = a_y

    @njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
    def solve(links, prescribed, arena, work):
        """Generalised accelerations of a block of chains (one linearly implicit step's
        system). Per lane, from the arena: the head's velocity in its frame (`VB_EVAL`),
        the joint rates (`THD_EVAL`) and `joint_rotations` of the angles; from the work
        array: the generalised joint force (`W_TAU`, N*m, > 0 increases theta, already
        corrected by -h k thetad) and the armature h d + h^2 k (`W_ARMATURE`). Writes the
        head's (omega_dot, vdot_x, vdot_y) in its frame (`BASE_ACC`) and the joint
        accelerations (`THETADD`); for a ``prescribed`` joint (same for all lanes), whose
        acceleration is `QDD_PRESCRIBED`, the torque its motion needs (`TAU_OUT`)."""
        n = links.shape[0]
        for r_ in range(3):
            for b in range(LANES):
                work[work_at(0, W_V + r_) + b] = real(arena[at(0, VB_EVAL + r_) + b])
        # Velocities, outward; c = v x (S qd) with S = (-1, 0, 0). The rotations are
        # converted once, here, for all three passes: stored by `joint_rotations` in both
        # precisions, they cost more.
        for i in range(1, n):
            length = real(links[i - 1, LINK_LENGTH])
            for b in range(LANES):
                ca = real(arena[at(i, ROT_COS) + b])
                sa = real(arena[at(i, ROT_SIN) + b])
                work[work_at(i, W_COS) + b] = ca
                work[work_at(i, W_SIN) + b] = sa
                w = work[work_at(i - 1, W_V) + b]
                tx = work[work_at(i - 1, W_V + 1) + b]
                ty = work[work_at(i - 1, W_V + 2) + b] - w * length
                qd = real(arena[at(i, THD_EVAL) + b])
                vx = ca * tx + sa * ty
                vy = -sa * tx + ca * ty
                work[work_at(i, W_V) + b] = w - qd
                work[work_at(i, W_V + 1) + b] = vx
                work[work_at(i, W_V + 2) + b] = vy
                work[work_at(i, W_C) + b] = -qd * vy
                work[work_at(i, W_C + 1) + b] = qd * vx
        # Rigid-body inertias about the front end and bias forces p = v x* (I v) - f_water;
        # the normal drag is integrated along the link by Gauss-Legendre quadrature.
        for i in range(n):
            c = real(links[i, LINK_COM])
            mx = real(links[i, LINK_MASS_X])
            my = real(links[i, LINK_MASS_Y])
            i00 = real(links[i, LINK_INERTIA]) + my * c * c
            i02 = -my * c
            length = real(links[i, LINK_LENGTH])
            lam_n = real(links[i, LINK_DRAG_N])
            lam_t = real(links[i, LINK_DRAG_T])
            for b in range(LANES):
                work[work_at(i, W_IA) + b] = i00
                work[work_at(i, W_IA + 1) + b] = zero
                work[work_at(i, W_IA + 2) + b] = i02
                work[work_at(i, W_IA + 3) + b] = mx
                work[work_at(i, W_IA + 4) + b] = zero
                work[work_at(i, W_IA + 5) + b] = my
                w = work[work_at(i, W_V) + b]
                vx = work[work_at(i, W_V + 1) + b]
                vy = work[work_at(i, W_V + 2) + b]
                h1 = mx * vx
                h2 = i02 * w + my * vy
                f0, m0 = _normal_drag_point(vy, w, length, lam_n, s0, w0)
                f1, m1 = _normal_drag_point(vy, w, length, lam_n, s1, w1)
                f2, m2 = _normal_drag_point(vy, w, length, lam_n, s2, w2)
                normal = f0 + f1 + f2
                torque = m0 + m1 + m2
                work[work_at(i, W_PA) + b] = -vy * h1 + vx * h2 - torque
                work[work_at(i, W_PA + 1) + b] = -w * h2 + lam_t * vx * abs(vx)
                work[work_at(i, W_PA + 2) + b] = w * h1 - normal
        # Lighthill's reactive force at the tail tip (s = L of the last link): the lateral
        # momentum m w the body sheds into its wake, F = 1/2 m w^2 t - m u w n, with u and
        # w the tip's velocity along and across the link; its moment about the front end
        # is -L F_n.
        tip = n - 1
        m_tip = real(links[tip, LINK_REACTIVE])
        if m_tip != zero:
            length = real(links[tip, LINK_LENGTH])
            for b in range(LANES):
                u = work[work_at(tip, W_V + 1) + b]
                wn = work[work_at(tip, W_V + 2) + b] - work[work_at(tip, W_V) + b] * length
                f_t = half * m_tip * wn * wn
                f_n = -m_tip * u * wn
                work[work_at(tip, W_PA) + b] += length * f_n
                work[work_at(tip, W_PA + 1) + b] -= f_t
                work[work_at(tip, W_PA + 2) + b] -= f_n
        # Articulated inertias and bias forces, inward.
        for i in range(n - 1, 0, -1):
            j = i - 1
            length = real(links[i - 1, LINK_LENGTH])
            # The joint's mode a constant in each loop: as a select, the prescribed
            # acceleration would be loaded and converted in every lane of every joint.
            if prescribed[j]:
                for b in range(LANES):
                    inward_link(arena, work, i, j, b, length, True)
            else:
                for b in range(LANES):
                    inward_link(arena, work, i, j, b, length, False)
        # The free head: IA_0 a_0 = -pA_0, by Cholesky.
        for b in range(LANES):
            l00 = np.sqrt(work[work_at(0, W_IA) + b])
            l10 = work[work_at(0, W_IA + 1) + b] / l00
            l20 = work[work_at(0, W_IA + 2) + b] / l00
            l11 = np.sqrt(work[work_at(0, W_IA + 3) + b] - l10 * l10)
            l21 = (work[work_at(0, W_IA + 4) + b] - l20 * l10) / l11
            l22 = np.sqrt(work[work_at(0, W_IA + 5) + b] - l20 * l20 - l21 * l21)
            y0 = -work[work_at(0, W_PA) + b] / l00
            y1 = (-work[work_at(0, W_PA + 1) + b] - l10 * y0) / l11
            y2 = (-work[work_at(0, W_PA + 2) + b] - l20 * y0 - l21 * y1) / l22
            x2 = y2 / l22
            x1 = (y1 - l21 * x2) / l11
            x0 = (y0 - l10 * x1 - l20 * x2) / l00
            arena[at(0, BASE_ACC) + b] = x0
            arena[at(0, BASE_ACC + 1) + b] = x1
            arena[at(0, BASE_ACC + 2) + b] = x2
            work[work_at(0, W_A) + b] = x0
            work[work_at(0, W_A + 1) + b] = x1
            work[work_at(0, W_A + 2) + b] = x2
        # Accelerations, outward.
        for i in range(1, n):
            j = i - 1
            length = real(links[i - 1, LINK_LENGTH])
            if prescribed[j]:  # a constant in each loop, as inward
                for b in range(LANES):
                    outward_link(arena, work, i, j, b, length, True)
            else:
                for b in range(LANES):
                    outward_link(arena, work, i, j, b, length, False)

    return solve


# The engine's solve, in `SOLVE_REAL`.
accelerations = _articulated_body_solve(SOLVE_REAL)
# The same solve in float64: `generalized_accelerations`', and the reference the engine's
# is measured against (`benchmarks/single_precision.py`, `tests/test_solve_precision.py`).
accelerations_double = _articulated_body_solve(np.float64)


def generalized_accelerations(
    links: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
    prescribed: np.ndarray | None = None,
    qdd_prescribed: np.ndarray | None = None,
    return_torque: bool = False,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """(x'', y'', phi0'', theta_j'') in world coordinates for one state (q, qd) and joint
    torques ``tau`` (N*m), with no implicit terms: the plain equations of motion, solved in
    float64 (`accelerations_double`).

    ``prescribed`` (bool, one per joint; default none) flags joints that follow the
    accelerations ``qdd_prescribed`` (rad/s^2, one per joint, read where flagged; default 0)
    instead of their torque: the hybrid dynamics of the prescribed mode. With
    ``return_torque`` the result is (accelerations, torque), the torque (N*m, one per joint)
    each joint transmits: ``tau`` at a free joint, the torque its motion needs at a
    prescribed one (`TAU_OUT`).
    """
    n = links.shape[0]
    nj = n - 1
    fixed = np.zeros(nj, dtype=np.bool_) if prescribed is None else np.asarray(prescribed, bool)
    qdd_fixed = np.zeros(nj) if qdd_prescribed is None else np.asarray(qdd_prescribed, float)
    phi = q[2]
    c, s = math.cos(phi), math.sin(phi)
    vb = np.array([qd[2], c * qd[0] + s * qd[1], -s * qd[0] + c * qd[1]])
    arena = new_arena(n).reshape(n + 1, -1, BLOCK)
    arena[0, VB_EVAL : VB_EVAL + 3] = vb[:, None]
    arena[1:n, TH_EVAL] = q[3:, None]
    arena[1:n, THD_EVAL] = qd[3:, None]
    arena[1:n, QDD_PRESCRIBED] = np.where(fixed, qdd_fixed, 0.0)[:, None]
    work = np.zeros((n, WORK_ROWS, BLOCK))
    work[1:n, W_TAU] = tau[:, None]
    flat = arena.reshape(-1)
    joint_rotations(flat, nj)
    accelerations_double(links, np.ascontiguousarray(fixed), flat, work.reshape(-1))
    base_acc = arena[0, BASE_ACC : BASE_ACC + 3, 0]
    # Classical acceleration of the snout tip: R (vdot_b + omega x v_b).
    ax = base_acc[1] - vb[0] * vb[2]
    ay = base_acc[2] + vb[0] * vb[1]
    acc = np.concatenate([[c * ax - s * ay, s * ax + c * ay, base_acc[0]], arena[1:n, THETADD, 0]])
    if return_torque:
        return acc, np.where(fixed, arena[1:n, TAU_OUT, 0], np.asarray(tau, dtype=float))
    return acc


@njit(cache=True)
def energy_momentum(links, q, qd):
    """Kinetic energy (J), linear momentum (2, kg m/s) and angular momentum about the world
    origin (kg m^2/s) of the chain, water's added mass included, at the state (q, qd)."""
    n = links.shape[0]
    phi = q[2]
    c, s = math.cos(phi), math.sin(phi)
    w, vx, vy = qd[2], c * qd[0] + s * qd[1], -s * qd[0] + c * qd[1]
    x, y = q[0], q[1]
    kinetic = 0.0
    momentum = np.zeros(2)
    angular = 0.0
    for i in range(n):
        if i > 0:
            length = links[i - 1, LINK_LENGTH]
            x -= length * math.cos(phi)
            y -= length * math.sin(phi)
            ca, sa = math.cos(q[2 + i]), -math.sin(q[2 + i])
            ty = vy - w * length
            w, vx, vy = w - qd[2 + i], ca * vx + sa * ty, -sa * vx + ca * ty
            phi -= q[2 + i]
        com = links[i, LINK_COM]
        my = links[i, LINK_MASS_Y]
        # h = I v about the front end, in link axes.
        h0 = (links[i, LINK_INERTIA] + my * com * com) * w - my * com * vy
        h1 = links[i, LINK_MASS_X] * vx
        h2 = -my * com * w + my * vy
        kinetic += 0.5 * (w * h0 + vx * h1 + vy * h2)
        px = math.cos(phi) * h1 - math.sin(phi) * h2
        py = math.sin(phi) * h1 + math.cos(phi) * h2
        momentum[0] += px
        momentum[1] += py
        angular += h0 + x * py - y * px
    return kinetic, momentum, angular
