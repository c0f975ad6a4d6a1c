"""Planar articulated-body dynamics of a swimming chain, one particle, one step (numba).

Reduced coordinates: the head's snout-tip position (x, y) and heading phi0 in the world,
and the joint angles theta_j. Link i's frame sits at its front end, x along the body
(forward), y to its left; theta_j = phi_{j-1} - phi_j, so theta > 0 bends the body concave
to the left. Spatial vectors are planar (omega, v_x, v_y), Featherstone's convention; the
head's velocity is kept in its own frame, where its spatial acceleration is the time
derivative of its velocity components.

Featherstone's articulated-body algorithm solves (M + diag(h d + h^2 k)) qdd = f - h k qd
in O(n), which is one linearly implicit Euler step for the joint-local damping d and
stiffness k of muscles and springs: their stiffness would otherwise force steps far below
a millisecond. Joints flagged as prescribed follow a given acceleration (hybrid dynamics),
and report the torque that motion takes.

Link data columns (`LINK_*`): length, distance of the centre of mass behind the front end,
mass along and across the link (water's added mass included), rotational inertia about the
centre of mass, normal and tangential drag factors 1/2 rho C A.
"""

import math

import numpy as np
from numba import njit

LINK_LENGTH, LINK_COM, LINK_MASS_X, LINK_MASS_Y, LINK_INERTIA, LINK_DRAG_N, LINK_DRAG_T = range(7)
LINK_COLUMNS = 7
# Reassociation and fused multiply-adds (about 15 % faster here); NaN and infinity keep
# their meaning, so a blown-up state is still detected.
FASTMATH = {"contract", "reassoc", "nsz", "arcp", "afn"}


@njit(cache=True, fastmath=FASTMATH)
def link_inertia(links, i, out):
    """out[i] = spatial inertia (3x3) of link i about its front end, in its own axes."""
    c = links[i, LINK_COM]
    my = links[i, LINK_MASS_Y]
    out[i, 0, 0] = links[i, LINK_INERTIA] + my * c * c
    out[i, 0, 1] = 0.0
    out[i, 0, 2] = -my * c
    out[i, 1, 0] = 0.0
    out[i, 1, 1] = links[i, LINK_MASS_X]
    out[i, 1, 2] = 0.0
    out[i, 2, 0] = -my * c
    out[i, 2, 1] = 0.0
    out[i, 2, 2] = my


# Columns of the per-link work array of `accelerations` (Featherstone's names): spatial
# velocity v, velocity-product acceleration c, articulated bias force pA, U = IA S and the
# acceleration a take 3 columns each; u = tau - S^T pA, D = S^T U (+ armature), and the
# cos and sin of the link's rotation relative to its parent one each.
W_V, W_C, W_PA, W_BIG_U, W_A = 0, 3, 6, 9, 12
W_SMALL_U, W_D, W_COS, W_SIN = 15, 16, 17, 18
WORK_COLUMNS = 19


@njit(cache=True, fastmath=FASTMATH)
def joint_rotations(theta, work):
    """cos and sin of each child link's rotation relative to its parent (-theta)."""
    for i in range(1, theta.shape[0] + 1):
        work[i, W_COS] = math.cos(theta[i - 1])
        work[i, W_SIN] = -math.sin(theta[i - 1])


@njit(cache=True, fastmath=FASTMATH)
def _drag(links, i, w, vx, vy, quad_s, quad_w):
    """Water force on link i moving at (w, vx, vy): planar spatial force at its front end in
    its axes, (N*m, N, N)."""
    length = links[i, LINK_LENGTH]
    lam_n = links[i, LINK_DRAG_N]
    torque = 0.0
    normal = 0.0
    for q in range(quad_s.size):
        s = quad_s[q] * length
        vn = vy - w * s
        fq = -lam_n * quad_w[q] * vn * abs(vn)
        normal += fq
        torque -= s * fq
    return torque, -links[i, LINK_DRAG_T] * vx * abs(vx), normal


@njit(cache=True, fastmath=FASTMATH)
def _transform_inertia_to_parent(ia, ca, sa, length, work_ia, parent):
    """work_ia[parent] += X^T ia X for a symmetric ia, X the motion transform parent -> child:
    X = [[1, 0, 0], [b1, ca, sa], [b2, -sa, ca]], b1 = -L sa, b2 = -L ca."""
    b1 = -length * sa
    b2 = -length * ca
    # B = ia X, column by column.
    b00 = ia[0, 0] + ia[0, 1] * b1 + ia[0, 2] * b2
    b10 = ia[1, 0] + ia[1, 1] * b1 + ia[1, 2] * b2
    b20 = ia[2, 0] + ia[2, 1] * b1 + ia[2, 2] * b2
    b01 = ia[0, 1] * ca - ia[0, 2] * sa
    b11 = ia[1, 1] * ca - ia[1, 2] * sa
    b21 = ia[2, 1] * ca - ia[2, 2] * sa
    b02 = ia[0, 1] * sa + ia[0, 2] * ca
    b12 = ia[1, 1] * sa + ia[1, 2] * ca
    b22 = ia[2, 1] * sa + ia[2, 2] * ca
    r00 = b00 + b1 * b10 + b2 * b20
    r01 = b01 + b1 * b11 + b2 * b21
    r02 = b02 + b1 * b12 + b2 * b22
    r11 = ca * b11 - sa * b21
    r12 = ca * b12 - sa * b22
    r22 = sa * b12 + ca * b22
    work_ia[parent, 0, 0] += r00
    work_ia[parent, 0, 1] += r01
    work_ia[parent, 1, 0] += r01
    work_ia[parent, 0, 2] += r02
    work_ia[parent, 2, 0] += r02
    work_ia[parent, 1, 1] += r11
    work_ia[parent, 1, 2] += r12
    work_ia[parent, 2, 1] += r12
    work_ia[parent, 2, 2] += r22


@njit(cache=True, fastmath=FASTMATH)
def _solve3(work_ia, b, out):
    """out = m^-1 b for the symmetric positive definite 3x3 m = work_ia[0] (Cholesky)."""
    l00 = math.sqrt(work_ia[0, 0, 0])
    l10 = work_ia[0, 1, 0] / l00
    l20 = work_ia[0, 2, 0] / l00
    l11 = math.sqrt(work_ia[0, 1, 1] - l10 * l10)
    l21 = (work_ia[0, 2, 1] - l20 * l10) / l11
    l22 = math.sqrt(work_ia[0, 2, 2] - l20 * l20 - l21 * l21)
    y0 = b[0] / l00
    y1 = (b[1] - l10 * y0) / l11
    y2 = (b[2] - l20 * y0 - l21 * y1) / l22
    out[2] = y2 / l22
    out[1] = (y1 - l21 * out[2]) / l11
    out[0] = (y0 - l10 * out[1] - l20 * out[2]) / l00


@njit(cache=True, fastmath=FASTMATH)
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
    work_ia,
    scratch,
    base_acc,
    thetadd,
    tau_out,
):
    """Generalised accelerations of the chain (one linearly implicit step's system).

    ``work`` (n_links, `WORK_COLUMNS`) must hold `joint_rotations` of the current angles.
    ``tau`` is the generalised force on each joint (N*m, > 0 increases theta), already
    corrected by -h k thetad; ``armature`` is h d + h^2 k per joint. ``base_acc`` receives the
    head's (omega_dot, vdot_x, vdot_y) in its frame, ``thetadd`` the joint accelerations.
    ``tau_out`` receives the torque each joint transmits: for a prescribed joint the torque
    the prescribed motion needs. ``scratch`` is a (5, 3) work array.
    """
    n = links.shape[0]
    # Velocities, outward.
    work[0, W_V] = vb[0]
    work[0, W_V + 1] = vb[1]
    work[0, W_V + 2] = vb[2]
    for i in range(1, n):
        ca = work[i, W_COS]
        sa = work[i, W_SIN]
        w = work[i - 1, W_V]
        tx = work[i - 1, W_V + 1]
        ty = work[i - 1, W_V + 2] - w * links[i - 1, LINK_LENGTH]
        qd = thetad[i - 1]
        vx = ca * tx + sa * ty
        vy = -sa * tx + ca * ty
        work[i, W_V] = w - qd
        work[i, W_V + 1] = vx
        work[i, W_V + 2] = vy
        # c = v x (S qd), S = (-1, 0, 0).
        work[i, W_C] = 0.0
        work[i, W_C + 1] = -qd * vy
        work[i, W_C + 2] = qd * vx
    # Rigid-body inertias and bias forces p = v x* I v - f_water.
    for i in range(n):
        link_inertia(links, i, work_ia)
        w = work[i, W_V]
        vx = work[i, W_V + 1]
        vy = work[i, W_V + 2]
        # I v has components (h0, h1, h2); the bias v x* (I v) needs only h1 and h2.
        h1 = work_ia[i, 1, 1] * vx
        h2 = work_ia[i, 2, 0] * w + work_ia[i, 2, 2] * vy
        f0, f1, f2 = _drag(links, i, w, vx, vy, quad_s, quad_w)
        work[i, W_PA] = -vy * h1 + vx * h2 - f0
        work[i, W_PA + 1] = -w * h2 - f1
        work[i, W_PA + 2] = w * h1 - f2
    # Articulated inertias and bias forces, inward.
    ia = scratch[1:4]
    pa = scratch[4]
    for i in range(n - 1, 0, -1):
        j = i - 1
        if prescribed[j]:
            s_acc = -qdd_prescribed[j]
            for r in range(3):
                acc = work[i, W_PA + r] + work_ia[i, r, 0] * s_acc
                for c in range(3):
                    ia[r, c] = work_ia[i, r, c]
                    acc += work_ia[i, r, c] * work[i, W_C + c]
                pa[r] = acc
        else:
            d = work_ia[i, 0, 0] + armature[j]
            inv_d = 1.0 / d
            u = tau[j] + work[i, W_PA]  # tau - S^T pA
            work[i, W_D] = d
            work[i, W_SMALL_U] = u
            for r in range(3):
                work[i, W_BIG_U + r] = -work_ia[i, r, 0]  # U = IA S
            for r in range(3):
                ur = work[i, W_BIG_U + r] * inv_d
                for c in range(3):
                    ia[r, c] = work_ia[i, r, c] - ur * work[i, W_BIG_U + c]
            for r in range(3):
                acc = work[i, W_PA + r] + work[i, W_BIG_U + r] * u * inv_d
                for c in range(3):
                    acc += ia[r, c] * work[i, W_C + c]
                pa[r] = acc
        length = links[i - 1, LINK_LENGTH]
        ca = work[i, W_COS]
        sa = work[i, W_SIN]
        _transform_inertia_to_parent(ia, ca, sa, length, work_ia, i - 1)
        fx = ca * pa[1] - sa * pa[2]
        fy = sa * pa[1] + ca * pa[2]
        work[i - 1, W_PA] += pa[0] - length * fy
        work[i - 1, W_PA + 1] += fx
        work[i - 1, W_PA + 2] += fy
    minus_p = scratch[0]
    for r in range(3):
        minus_p[r] = -work[0, W_PA + r]
    _solve3(work_ia, minus_p, base_acc)
    # Accelerations, outward.
    work[0, W_A] = base_acc[0]
    work[0, W_A + 1] = base_acc[1]
    work[0, W_A + 2] = base_acc[2]
    for i in range(1, n):
        j = i - 1
        ca = work[i, W_COS]
        sa = work[i, W_SIN]
        length = links[i - 1, LINK_LENGTH]
        a0 = work[i - 1, W_A]
        tx = work[i - 1, W_A + 1]
        ty = work[i - 1, W_A + 2] - a0 * length
        a_w = a0 + work[i, W_C]
        a_x = ca * tx + sa * ty + work[i, W_C + 1]
        a_y = -sa * tx + ca * ty + work[i, W_C + 2]
        if prescribed[j]:
            qdd = qdd_prescribed[j]
            a_w -= qdd
            # Torque across the joint: S^T (IA a + pA) of the subtree behind it.
            force0 = (
                work[i, W_PA]
                + work_ia[i, 0, 0] * a_w
                + work_ia[i, 0, 1] * a_x
                + (work_ia[i, 0, 2] * a_y)
            )
            tau_out[j] = -force0
        else:
            ua = work[i, W_BIG_U] * a_w + work[i, W_BIG_U + 1] * a_x + work[i, W_BIG_U + 2] * a_y
            qdd = (work[i, W_SMALL_U] - ua) / work[i, W_D]
            a_w -= qdd
            tau_out[j] = tau[j]
        thetadd[j] = qdd
        work[i, W_A] = a_w
        work[i, W_A + 1] = a_x
        work[i, W_A + 2] = a_y


@njit(cache=True, fastmath=FASTMATH)
def generalized_accelerations(links, quad_s, quad_w, q, qd, tau):
    """(x'', y'', phi0'', theta_j'') in world coordinates for the state (q, qd) and joint
    torques ``tau`` (N*m), with no implicit terms: the plain equations of motion."""
    n = links.shape[0]
    nj = n - 1
    phi = q[2]
    c, s = math.cos(phi), math.sin(phi)
    vb = np.array([qd[2], c * qd[0] + s * qd[1], -s * qd[0] + c * qd[1]])
    zeros = np.zeros(nj)
    work = np.zeros((n, WORK_COLUMNS))
    work_ia = np.empty((n, 3, 3))
    base_acc = np.empty(3)
    thetadd = np.empty(nj)
    tau_out = np.empty(nj)
    joint_rotations(q[3:], work)
    accelerations(
        links,
        quad_s,
        quad_w,
        vb,
        qd[3:].copy(),
        tau,
        zeros,
        np.zeros(nj, dtype=np.bool_),
        zeros,
        work,
        work_ia,
        np.empty((5, 3)),
        base_acc,
        thetadd,
        tau_out,
    )
    out = np.empty(n + 2)
    # Classical acceleration of the snout tip: R (vdot_b + omega x v_b).
    ax = base_acc[1] - vb[0] * vb[2]
    ay = base_acc[2] + vb[0] * vb[1]
    out[0] = c * ax - s * ay
    out[1] = s * ax + c * ay
    out[2] = base_acc[0]
    out[3:] = thetadd
    return out


@njit(cache=True)
def energy_momentum(links, q, qd):
    """Kinetic energy (J), linear momentum (2, kg m/s) and angular momentum about the world
    origin (kg m^2/s) of the chain, water's added mass included, at the state (q, qd)."""
    n = links.shape[0]
    work = np.zeros((n, WORK_COLUMNS))
    work_ia = np.empty((n, 3, 3))
    joint_rotations(q[3:], work)
    phi = q[2]
    c, s = math.cos(phi), math.sin(phi)
    work[0, W_V] = qd[2]
    work[0, W_V + 1] = c * qd[0] + s * qd[1]
    work[0, W_V + 2] = -s * qd[0] + c * qd[1]
    x, y = q[0], q[1]
    kinetic = 0.0
    momentum = np.zeros(2)
    angular = 0.0
    for i in range(n):
        if i > 0:
            w = work[i - 1, W_V]
            tx = work[i - 1, W_V + 1]
            ty = work[i - 1, W_V + 2] - w * links[i - 1, LINK_LENGTH]
            ca, sa = work[i, W_COS], work[i, W_SIN]
            work[i, W_V] = w - qd[2 + i]
            work[i, W_V + 1] = ca * tx + sa * ty
            work[i, W_V + 2] = -sa * tx + ca * ty
            x -= links[i - 1, LINK_LENGTH] * math.cos(phi)
            y -= links[i - 1, LINK_LENGTH] * math.sin(phi)
            phi -= q[2 + i]
        link_inertia(links, i, work_ia)
        h = np.zeros(3)
        for r in range(3):
            for k in range(3):
                h[r] += work_ia[i, r, k] * work[i, W_V + k]
            kinetic += 0.5 * work[i, W_V + r] * h[r]
        px = math.cos(phi) * h[1] - math.sin(phi) * h[2]
        py = math.sin(phi) * h[1] + math.cos(phi) * h[2]
        momentum[0] += px
        momentum[1] += py
        angular += h[0] + x * py - y * px
    return kinetic, momentum, angular
