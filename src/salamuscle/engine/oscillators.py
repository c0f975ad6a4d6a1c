"""The CPG's oscillators on a block of particles (numba): `salamuscle.model.cpg`'s equations
integrated in the engine's lanes, with the body's stretch fed back.

Per block, the oscillators' rows lie in a flat array of `OSC_ROWS` rows of N oscillators
of `BLOCK` lanes: element (row, i, b) at ``osc_at(row, i, n) + b``; the couplings' weight
and bias likewise in a second array, (row, e, b).

The step (Heun's method, second order): at the step's start the rates f_n at the state
x_n and the stretch of the body's state y_n; within the step, a stage's stimulation at
t_n + alpha h comes from x_n + alpha h f_n; after the body's step, the predictor x~ = x_n +
h f_n, its rates f~ with the stretch of y_{n+1}, and x_{n+1} = x_n + h/2 (f_n + f~). The
body feeds the oscillators explicitly, one step behind at most: their rates are slow
(1/s a few tens) beside the body's stiff terms.
"""

import numpy as np
from numba import njit

from salamuscle.base.vecmath import ERROR_MODEL, FASTMATH, sin_cos_any
from salamuscle.engine.forces import JOINT_REST_LENGTH
from salamuscle.engine.lanes import (
    ARM_R,
    BLOCK,
    L_LAG,
    LANES,
    START,
    STIM,
    THETA,
    THETAD,
    at,
    lane_at,
)
from salamuscle.model.cpg import (
    amplitude_accel_kernel,
    burst_kernel,
    coupling_kernel,
    phase_rate_kernel,
    stretch_kernel,
)

# The state x (phase, amplitude, its rate), its rates f at the step's start, the
# predictor's state and rates, the node's parameters (2 pi nu, R, the feedback's gains),
# the burst's delay (rad), the stretch and the summed coupling.
O_THETA, O_R, O_RD = 0, 1, 2
O_F_THETA, O_F_R, O_F_RD = 3, 4, 5
O_P_THETA, O_P_R, O_P_RD = 6, 7, 8
O_G_THETA, O_G_R, O_G_RD = 9, 10, 11
O_NU, O_AMP, O_GAIN_PHASE, O_GAIN_AMP, O_OFFSET, O_STRETCH, O_COUPLING, O_LEAD = range(12, 20)
OSC_ROWS = 20
E_W, E_PHI = 0, 1
EDGE_ROWS = 2
# Columns of the engine's per-particle inputs: the nodes (P, N, `NODE_COLUMNS`), as
# `CPG.node_table`; the state (P, N, 3), as `CPG.initial_state`.
NODE_NU, NODE_AMP, NODE_GAIN_PHASE, NODE_GAIN_AMP, NODE_LEAD = range(5)
NODE_COLUMNS = 5


@njit(inline="always")
def osc_at(row, i, n):
    """Offset of lane 0 of oscillator (or coupling) ``i`` of ``n`` in ``row``."""
    return (np.uint64(row) * np.uint64(n) + np.uint64(i)) * LANES


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def load_oscillators(osc, edge, lane, p_first, n_particles, nodes, edge_values, state):
    """The block's particles' oscillators (lanes past the last particle repeat it); a set's
    time lag (`L_LAG`, s) delays its bursts by the phase 2 pi nu_i lag."""
    n = nodes.shape[1]
    n_edges = edge_values.shape[1]
    for b in range(BLOCK):
        p = min(p_first + b, n_particles - 1)
        for i in range(n):
            osc[osc_at(O_THETA, i, n) + b] = state[p, i, 0]
            osc[osc_at(O_R, i, n) + b] = state[p, i, 1]
            osc[osc_at(O_RD, i, n) + b] = state[p, i, 2]
            osc[osc_at(O_NU, i, n) + b] = nodes[p, i, NODE_NU]
            osc[osc_at(O_AMP, i, n) + b] = nodes[p, i, NODE_AMP]
            osc[osc_at(O_GAIN_PHASE, i, n) + b] = nodes[p, i, NODE_GAIN_PHASE]
            osc[osc_at(O_GAIN_AMP, i, n) + b] = nodes[p, i, NODE_GAIN_AMP]
            osc[osc_at(O_LEAD, i, n) + b] = nodes[p, i, NODE_LEAD]
            osc[osc_at(O_OFFSET, i, n) + b] = nodes[p, i, NODE_NU] * lane[lane_at(L_LAG) + b]
        for e in range(n_edges):
            edge[osc_at(E_W, e, n_edges) + b] = edge_values[p, e, 0]
            edge[osc_at(E_PHI, e, n_edges) + b] = edge_values[p, e, 1]


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def store_oscillators(osc, p_first, n_particles, state):
    """The block's oscillators' state back into ``state`` (P, N, 3)."""
    n = state.shape[1]
    for b in range(BLOCK):
        p = p_first + b
        if p >= n_particles:
            continue
        for i in range(n):
            state[p, i, 0] = osc[osc_at(O_THETA, i, n) + b]
            state[p, i, 1] = osc[osc_at(O_R, i, n) + b]
            state[p, i, 2] = osc[osc_at(O_RD, i, n) + b]


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def body_stretch(osc, n, arena, joints):
    """Each muscle's sensed stretch (`O_STRETCH`) at the body's state in slot START."""
    for j in range(n // 2):
        d = joints[j, JOINT_REST_LENGTH]
        for b in range(LANES):
            s, c = sin_cos_any(0.5 * arena[at(j + 1, THETA + START) + b])
            left = stretch_kernel(
                s / c,
                arena[at(j + 1, THETAD + START) + b],
                d,
                arena[at(j + 1, ARM_R) + b],
                osc[osc_at(O_LEAD, 2 * j, n) + b],
            )
            osc[osc_at(O_STRETCH, 2 * j, n) + b] = left
            osc[osc_at(O_STRETCH, 2 * j + 1, n) + b] = -left


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def oscillator_rates(osc, n, edge, pairs, a, src, dst):
    """The rates (rows ``dst`` .. ``dst`` + 2) at the state in rows ``src`` .. ``src`` + 2,
    with the stretch `O_STRETCH`."""
    n_edges = pairs.shape[0]
    for i in range(n):
        for b in range(LANES):
            osc[osc_at(O_COUPLING, i, n) + b] = 0.0
    for e in range(n_edges):
        i = pairs[e, 0]
        k = pairs[e, 1]
        for b in range(LANES):
            osc[osc_at(O_COUPLING, i, n) + b] += coupling_kernel(
                osc[osc_at(src, i, n) + b],
                osc[osc_at(src, k, n) + b],
                osc[osc_at(src + 1, k, n) + b],
                edge[osc_at(E_W, e, n_edges) + b],
                edge[osc_at(E_PHI, e, n_edges) + b],
            )
    for i in range(n):
        for b in range(LANES):
            xi = osc[osc_at(O_STRETCH, i, n) + b]
            r = osc[osc_at(src + 1, i, n) + b]
            r_dot = osc[osc_at(src + 2, i, n) + b]
            osc[osc_at(dst, i, n) + b] = phase_rate_kernel(
                osc[osc_at(src, i, n) + b],
                osc[osc_at(O_NU, i, n) + b],
                osc[osc_at(O_COUPLING, i, n) + b],
                xi,
                osc[osc_at(O_GAIN_PHASE, i, n) + b],
            )
            osc[osc_at(dst + 1, i, n) + b] = r_dot
            osc[osc_at(dst + 2, i, n) + b] = amplitude_accel_kernel(
                r, r_dot, osc[osc_at(O_AMP, i, n) + b], xi, osc[osc_at(O_GAIN_AMP, i, n) + b], a
            )


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def start_step(osc, n, edge, pairs, a, arena, joints):
    """f_n: the rates at x_n with the stretch of the body's y_n (slot START)."""
    body_stretch(osc, n, arena, joints)
    oscillator_rates(osc, n, edge, pairs, a, O_THETA, O_F_THETA)


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def end_step(osc, n, edge, pairs, a, arena, joints, h):
    """x_{n+1} by Heun's method, the body's y_{n+1} in slot START. A state that stopped
    being finite (its lane's body blew up) starts again at phase 0 and amplitude 0."""
    for i in range(n):
        for r_ in range(3):
            for b in range(LANES):
                osc[osc_at(O_P_THETA + r_, i, n) + b] = (
                    osc[osc_at(O_THETA + r_, i, n) + b] + h * osc[osc_at(O_F_THETA + r_, i, n) + b]
                )
    body_stretch(osc, n, arena, joints)
    oscillator_rates(osc, n, edge, pairs, a, O_P_THETA, O_G_THETA)
    for i in range(n):
        for r_ in range(3):
            for b in range(LANES):
                x = osc[osc_at(O_THETA + r_, i, n) + b] + 0.5 * h * (
                    osc[osc_at(O_F_THETA + r_, i, n) + b] + osc[osc_at(O_G_THETA + r_, i, n) + b]
                )
                # abs(NaN) < inf is False.
                osc[osc_at(O_THETA + r_, i, n) + b] = x if abs(x) < np.inf else 0.0


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def stimulate_oscillators(arena, osc, n, duty, elapsed):
    """Every muscle's stimulation (`STIM`) ``elapsed`` s into the step: the burst at x_n +
    elapsed f_n."""
    for j in range(n // 2):
        duty_j = duty[j]
        for s in range(2):
            i = 2 * j + s
            for b in range(LANES):
                theta = osc[osc_at(O_THETA, i, n) + b] + elapsed * osc[osc_at(O_F_THETA, i, n) + b]
                r = osc[osc_at(O_R, i, n) + b] + elapsed * osc[osc_at(O_F_R, i, n) + b]
                arena[at(j + 1, STIM + s) + b] = burst_kernel(
                    theta, osc[osc_at(O_OFFSET, i, n) + b], duty_j, r
                )


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def record_oscillators(osc, n, p0, n_particles, rec, out_osc):
    """Phase and amplitude of each oscillator as record ``rec`` of ``out_osc`` (P, T, N, 2)."""
    for b in range(BLOCK):
        p = p0 + b
        if p >= n_particles:
            continue
        for i in range(n):
            out_osc[p, rec, i, 0] = osc[osc_at(O_THETA, i, n) + b]
            out_osc[p, rec, i, 1] = osc[osc_at(O_R, i, n) + b]
