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

Every array carries a last axis of `BLOCK` particles ("lanes") that share the robot but
not the state: the innermost loops run over lanes, so the compiler can turn them into SIMD
instructions, and the lanes' independent chains of arithmetic overlap in the pipeline.

Link data columns (`LINK_*`): length, distance of the centre of mass behind the front end,
mass along and across the link (water's added mass included), rotational inertia about the
centre of mass, normal and tangential drag factors 1/2 rho C A.
"""

import math

import numpy as np
from numba import njit

from salamuscle.vecmath import ERROR_MODEL, FASTMATH, sin_cos

LINK_LENGTH, LINK_COM, LINK_MASS_X, LINK_MASS_Y, LINK_INERTIA, LINK_DRAG_N, LINK_DRAG_T = range(7)
LINK_COLUMNS = 7
# Lanes per block. LLVM vectorises a loop with fewer than 16 iterations only if it needs no
# run-time check that its arrays do not overlap, which numba's arrays always need.
BLOCK = 16

# Rows of the per-link work array (n_links, WORK_ROWS, BLOCK), Featherstone's names:
# spatial velocity v, velocity-product acceleration c, articulated bias force pA, U = IA S
# and the acceleration a (3 rows each), u = tau - S^T pA, D = S^T U (+ armature), cos and sin
# of the link's rotation relative to its parent, and the symmetric articulated inertia IA
# (6 rows: 00, 01, 02, 11, 12, 22).
W_V, W_C, W_PA, W_U, W_A = 0, 3, 6, 9, 12
W_SMALL_U, W_D, W_COS, W_SIN = 15, 16, 17, 18
W_IA = 19
WORK_ROWS = 25


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def joint_rotations(theta, work):
    """cos and sin of each child link's rotation relative to its parent (-theta), per lane."""
    for i in range(1, theta.shape[0] + 1):
        for b in range(BLOCK):
            s, c = sin_cos(theta[i - 1, b])
            work[i, W_COS, b] = c
            work[i, W_SIN, b] = -s


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def accelerations(
    links,
    quad_s,
    quad_w,
    vb,
    thetad,
    tau,
    armature,
    prescribed,
    qdd_prescribed,
    work,
    base_acc,
    thetadd,
    tau_out,
):
    """Generalised accelerations of a block of chains (one linearly implicit step's system).

    Per lane: ``vb`` (3, B) the head's velocity in its frame; ``thetad``, ``tau`` (the
    generalised joint force, N*m, > 0 increases theta, already corrected by -h k thetad) and
    ``armature`` (h d + h^2 k) are (n_joints, B). ``work`` must hold `joint_rotations` of the
    current angles. ``base_acc`` (3, B) receives the head's (omega_dot, vdot_x, vdot_y) in
    its frame, ``thetadd`` the joint accelerations and ``tau_out`` the torque each joint
    transmits: for a ``prescribed`` joint (same for all lanes) the torque its motion needs.
    """
    n = links.shape[0]
    for b in range(BLOCK):
        work[0, W_V, b] = vb[0, b]
        work[0, W_V + 1, b] = vb[1, b]
        work[0, W_V + 2, b] = vb[2, b]
    # Velocities, outward; c = v x (S qd) with S = (-1, 0, 0).
    for i in range(1, n):
        length = links[i - 1, LINK_LENGTH]
        for b in range(BLOCK):
            ca = work[i, W_COS, b]
            sa = work[i, W_SIN, b]
            w = work[i - 1, W_V, b]
            tx = work[i - 1, W_V + 1, b]
            ty = work[i - 1, W_V + 2, b] - w * length
            qd = thetad[i - 1, b]
            vx = ca * tx + sa * ty
            vy = -sa * tx + ca * ty
            work[i, W_V, b] = w - qd
            work[i, W_V + 1, b] = vx
            work[i, W_V + 2, b] = vy
            work[i, W_C, b] = 0.0
            work[i, W_C + 1, b] = -qd * vy
            work[i, W_C + 2, b] = qd * vx
    # Rigid-body inertias about the front end and bias forces p = v x* (I v) - f_water; the
    # normal drag is integrated along the link by Gauss-Legendre quadrature.
    for i in range(n):
        c = links[i, LINK_COM]
        mx = links[i, LINK_MASS_X]
        my = links[i, LINK_MASS_Y]
        i00 = links[i, LINK_INERTIA] + my * c * c
        i02 = -my * c
        length = links[i, LINK_LENGTH]
        lam_n = links[i, LINK_DRAG_N]
        lam_t = links[i, LINK_DRAG_T]
        for b in range(BLOCK):
            work[i, W_IA, b] = i00
            work[i, W_IA + 1, b] = 0.0
            work[i, W_IA + 2, b] = i02
            work[i, W_IA + 3, b] = mx
            work[i, W_IA + 4, b] = 0.0
            work[i, W_IA + 5, b] = my
            w = work[i, W_V, b]
            vx = work[i, W_V + 1, b]
            vy = work[i, W_V + 2, b]
            h1 = mx * vx
            h2 = i02 * w + my * vy
            torque = 0.0
            normal = 0.0
            for q in range(quad_s.size):
                s = quad_s[q] * length
                vn = vy - w * s
                fq = -lam_n * quad_w[q] * vn * abs(vn)
                normal += fq
                torque -= s * fq
            work[i, W_PA, b] = -vy * h1 + vx * h2 - torque
            work[i, W_PA + 1, b] = -w * h2 + lam_t * vx * abs(vx)
            work[i, W_PA + 2, b] = w * h1 - normal
    # Articulated inertias and bias forces, inward.
    for i in range(n - 1, 0, -1):
        j = i - 1
        length = links[i - 1, LINK_LENGTH]
        fixed = prescribed[j]
        for b in range(BLOCK):
            a00 = work[i, W_IA, b]
            a01 = work[i, W_IA + 1, b]
            a02 = work[i, W_IA + 2, b]
            a11 = work[i, W_IA + 3, b]
            a12 = work[i, W_IA + 4, b]
            a22 = work[i, W_IA + 5, b]
            c1 = work[i, W_C + 1, b]
            c2 = work[i, W_C + 2, b]
            if fixed:
                # A prescribed joint passes the whole inertia on, with its known acceleration.
                s_acc = -qdd_prescribed[j, b]
                r00, r01, r02, r11, r12, r22 = a00, a01, a02, a11, a12, a22
                p0 = work[i, W_PA, b] + a00 * s_acc + a01 * c1 + a02 * c2
                p1 = work[i, W_PA + 1, b] + a01 * s_acc + a11 * c1 + a12 * c2
                p2 = work[i, W_PA + 2, b] + a02 * s_acc + a12 * c1 + a22 * c2
            else:
                d = a00 + armature[j, b]
                inv_d = 1.0 / d
                u = tau[j, b] + work[i, W_PA, b]  # tau - S^T pA
                work[i, W_D, b] = d
                work[i, W_SMALL_U, b] = u
                u0, u1, u2 = -a00, -a01, -a02  # U = IA S
                work[i, W_U, b] = u0
                work[i, W_U + 1, b] = u1
                work[i, W_U + 2, b] = u2
                r00 = a00 - u0 * u0 * inv_d
                r01 = a01 - u0 * u1 * inv_d
                r02 = a02 - u0 * u2 * inv_d
                r11 = a11 - u1 * u1 * inv_d
                r12 = a12 - u1 * u2 * inv_d
                r22 = a22 - u2 * u2 * inv_d
                p0 = work[i, W_PA, b] + u0 * u * inv_d + r01 * c1 + r02 * c2
                p1 = work[i, W_PA + 1, b] + u1 * u * inv_d + r11 * c1 + r12 * c2
                p2 = work[i, W_PA + 2, b] + u2 * u * inv_d + r12 * c1 + r22 * c2
            # Parent += X^T Ia X and X^T pa, X = [[1, 0, 0], [b1, ca, sa], [b2, -sa, ca]].
            ca = work[i, W_COS, b]
            sa = work[i, W_SIN, b]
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
            work[j, W_IA, b] += q00 + b1 * q10 + b2 * q20
            work[j, W_IA + 1, b] += q01 + b1 * q11 + b2 * q21
            work[j, W_IA + 2, b] += q02 + b1 * q12 + b2 * q22
            work[j, W_IA + 3, b] += ca * q11 - sa * q21
            work[j, W_IA + 4, b] += ca * q12 - sa * q22
            work[j, W_IA + 5, b] += sa * q12 + ca * q22
            fx = ca * p1 - sa * p2
            fy = sa * p1 + ca * p2
            work[j, W_PA, b] += p0 - length * fy
            work[j, W_PA + 1, b] += fx
            work[j, W_PA + 2, b] += fy
    # The free head: IA_0 a_0 = -pA_0, by Cholesky.
    for b in range(BLOCK):
        l00 = math.sqrt(work[0, W_IA, b])
        l10 = work[0, W_IA + 1, b] / l00
        l20 = work[0, W_IA + 2, b] / l00
        l11 = math.sqrt(work[0, W_IA + 3, b] - l10 * l10)
        l21 = (work[0, W_IA + 4, b] - l20 * l10) / l11
        l22 = math.sqrt(work[0, W_IA + 5, b] - l20 * l20 - l21 * l21)
        y0 = -work[0, W_PA, b] / l00
        y1 = (-work[0, W_PA + 1, b] - l10 * y0) / l11
        y2 = (-work[0, W_PA + 2, b] - l20 * y0 - l21 * y1) / l22
        x2 = y2 / l22
        x1 = (y1 - l21 * x2) / l11
        x0 = (y0 - l10 * x1 - l20 * x2) / l00
        base_acc[0, b] = x0
        base_acc[1, b] = x1
        base_acc[2, b] = x2
        work[0, W_A, b] = x0
        work[0, W_A + 1, b] = x1
        work[0, W_A + 2, b] = x2
    # Accelerations, outward.
    for i in range(1, n):
        j = i - 1
        length = links[i - 1, LINK_LENGTH]
        fixed = prescribed[j]
        for b in range(BLOCK):
            ca = work[i, W_COS, b]
            sa = work[i, W_SIN, b]
            a0 = work[j, W_A, b]
            tx = work[j, W_A + 1, b]
            ty = work[j, W_A + 2, b] - a0 * length
            a_w = a0
            a_x = ca * tx + sa * ty + work[i, W_C + 1, b]
            a_y = -sa * tx + ca * ty + work[i, W_C + 2, b]
            if fixed:
                qdd = qdd_prescribed[j, b]
                a_w -= qdd
                # Torque across the joint: S^T (IA a + pA) of the subtree behind it.
                tau_out[j, b] = -(
                    work[i, W_PA, b]
                    + work[i, W_IA, b] * a_w
                    + work[i, W_IA + 1, b] * a_x
                    + work[i, W_IA + 2, b] * a_y
                )
            else:
                ua = work[i, W_U, b] * a_w + work[i, W_U + 1, b] * a_x + work[i, W_U + 2, b] * a_y
                qdd = (work[i, W_SMALL_U, b] - ua) / work[i, W_D, b]
                a_w -= qdd
                tau_out[j, b] = tau[j, b]
            thetadd[j, b] = qdd
            work[i, W_A, b] = a_w
            work[i, W_A + 1, b] = a_x
            work[i, W_A + 2, b] = a_y


def _lanes(x: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(np.repeat(np.asarray(x, dtype=float)[..., None], BLOCK, axis=-1))


def generalized_accelerations(
    links: np.ndarray,
    quad_s: np.ndarray,
    quad_w: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
) -> np.ndarray:
    """(x'', y'', phi0'', theta_j'') in world coordinates for one state (q, qd) and joint
    torques ``tau`` (N*m), with no implicit terms: the plain equations of motion."""
    n = links.shape[0]
    nj = n - 1
    phi = q[2]
    c, s = math.cos(phi), math.sin(phi)
    vb = np.array([qd[2], c * qd[0] + s * qd[1], -s * qd[0] + c * qd[1]])
    work = np.zeros((n, WORK_ROWS, BLOCK))
    base_acc = np.empty((3, BLOCK))
    thetadd = np.empty((nj, BLOCK))
    tau_out = np.empty((nj, BLOCK))
    joint_rotations(_lanes(q[3:]), work)
    accelerations(
        links,
        quad_s,
        quad_w,
        _lanes(vb),
        _lanes(qd[3:]),
        _lanes(tau),
        np.zeros((nj, BLOCK)),
        np.zeros(nj, dtype=np.bool_),
        np.zeros((nj, BLOCK)),
        work,
        base_acc,
        thetadd,
        tau_out,
    )
    # Classical acceleration of the snout tip: R (vdot_b + omega x v_b).
    ax = base_acc[1, 0] - vb[0] * vb[2]
    ay = base_acc[2, 0] + vb[0] * vb[1]
    return np.concatenate([[c * ax - s * ay, s * ax + c * ay, base_acc[0, 0]], thetadd[:, 0]])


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
