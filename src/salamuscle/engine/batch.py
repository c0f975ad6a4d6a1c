"""The batched rollout: P parameter sets, the whole simulation inside one compiled call.

Each step, for each particle (in parallel over particles): stimulation, then activation
(exact update), then muscle forces from the current joint state, then joint torques
(muscles, or the PD controller, or the prescribed motion), passive joint springs, dampers
and mechanical stops, water, and the articulated-body solve of one linearly implicit step,
whose implicit part is the joint-local damping d and stiffness k of muscles, PD gains,
springs and stops: (M + beta d + beta^2 k) a = f + corrections, then
v_new = v_hat + beta a and q_new = q_hat + beta v_new.

- ``INTEGRATOR_EULER``: q_hat, v_hat the state at the step's start, beta = h, forces at
  the start. First order.
- ``INTEGRATOR_EXTRAPOLATED``: one Euler step of h and two of h/2, combined as
  2 y_{h/2} - y_h (Richardson extrapolation). Second order, L-stable, three solves a step.
- ``INTEGRATOR_BDF2``: the linearly implicit BDF2. Forces at the extrapolated state
  y* = 2 y_n - y_{n-1} (time t_{n+1}), linearised about it in the joint-local terms;
  q_hat = (4 q_n - q_{n-1})/3, v_hat likewise, beta = 2h/3. Second order whatever the
  linearisation (its error multiplies y_{n+1} - y* = O(h^2)), A-stable for the linearised
  stiff terms, one solve a step. The first step is an Euler step.
"""

import math

import numpy as np
from numba import njit, prange

from salamuscle.base.vecmath import ERROR_MODEL, FASTMATH, sin_cos, sin_cos_any
from salamuscle.engine.dynamics import LINK_LENGTH, accelerations, joint_rotations
from salamuscle.engine.forces import (
    JOINT_ARMATURE,
    JOINT_LIMIT,
    JOINT_REST_LENGTH,
    MODE_MUSCLE,
    MODE_PRESCRIBED,
    MODE_TORQUE,
    STIM_HELD,
    activate,
    energy_rates,
    joint_torques,
    motor_step,
    stimulate,
)
from salamuscle.engine.lanes import (
    ACT,
    ACT_EVAL,
    ACT_FAST,
    ACT_FAST_EVAL,
    ACT_FAST_USED,
    ACT_USED,
    ARM_R,
    BASE,
    BASE_ACC,
    BLOCK,
    DAMP,
    END,
    ENERGY,
    ENERGY_RATE,
    F_MAX,
    FAST_FRACTION,
    FIBRE,
    FIBRE_EV,
    FIBRE_HAT,
    FIBRE_V,
    FIBRE_V_EV,
    FORCE,
    L_BASE_VX,
    L_BASE_VY,
    L_BETA,
    L_COMBINE,
    L_FINITE,
    L_HEAD_COS,
    L_HEAD_SIN,
    L_LAG,
    L_LANE_BETA,
    L_OPT,
    L_SMOOTH,
    L_WAS_SMOOTH,
    L_WEIGHT,
    L_ZIG_LONGEST,
    L_ZIG_RUN,
    L_ZIGGED,
    LANES,
    LENGTH,
    LENGTH_PREV,
    MID,
    MTU_A,
    MTU_B,
    MTU_L_EV,
    NEW,
    POINT_X,
    POINT_Y,
    PREV,
    QDD_PRESCRIBED,
    ROT_COS,
    ROT_SIN,
    START,
    STIFF,
    STIM,
    STOP_TIME,
    T_SWITCH,
    TAU_APPLIED,
    TAU_CMD,
    TAU_NEXT,
    TAU_OUT,
    TAU_PHYS,
    TAU_SHIFT,
    TENDON_SLACK,
    TH_EVAL,
    THD_EVAL,
    THETA,
    THETA_MAX,
    THETA_MIN,
    THETAD,
    THETADD,
    TISSUE_C,
    TISSUE_K,
    VB,
    VB_EVAL,
    VELOCITY,
    W_ARMATURE,
    W_TAU,
    WAVE_AMP,
    WAVE_PHASE,
    ZIG_D,
    ZIG_V,
    at,
    lane_at,
    new_arena,
    new_lanes,
    new_work,
    work_at,
)
from salamuscle.engine.oscillators import (
    EDGE_ROWS,
    OSC_ROWS,
    end_step,
    load_oscillators,
    record_oscillators,
    start_step,
    stimulate_oscillators,
    store_oscillators,
)
from salamuscle.model.joint import length_rate_kernel, muscle_lengths_kernel
from salamuscle.model.tendon import (
    balanced_fibre_kernel,
    passive_fibre_length_kernel,
    unit_lengths_kernel,
)
from salamuscle.model.wave import joint_wave_kernel

INTEGRATOR_EULER, INTEGRATOR_EXTRAPOLATED, INTEGRATOR_BDF2 = 0, 1, 2
# Columns of the per-set, per-joint parameters (`rollout`'s ``muscles``): the muscles', the
# joint's parallel tissue (N*m/rad, N*m*s/rad), the tendon ratio (`salamuscle.model.tendon`) and
# the fast fibres' share of F_max (`salamuscle.model.fibres`).
MUSCLE_F_MAX, MUSCLE_L_OPT, MUSCLE_R, MUSCLE_TISSUE_K, MUSCLE_TISSUE_C = range(5)
MUSCLE_TENDON_RATIO, MUSCLE_FAST_FRACTION = 5, 6
MUSCLE_COLUMNS = 7
# Integer and float settings travel in two small arrays (indices below) to keep the
# compiled signature short. The features that cost in the lanes (tendons, fibre types) are
# not among them: they are `rollout`'s own arguments, fixed when it is compiled.
(
    I_MODE,
    I_STIM,
    I_INTEGRATOR,
    I_EULER_ACTIVATION,
    I_VELOCITY_FD,
    I_ENERGY_MODEL,
    I_CLAMP,
    I_N_STEPS,
    I_RECORD_EVERY,
    I_CONSISTENT_ARM,
) = range(10)
I_COUNT = 10
(
    F_DT,
    F_W,
    F_V_REL,
    F_AMPLITUDE,
    F_FREQUENCY,
    F_WAVE_FREQUENCY,
    F_SLOW_FRACTION,
    F_TABLE_T0,
    F_TABLE_DT,
    F_MOTOR_DECAY,
    F_MOTOR_MEAN,
    F_CPG_CONVERGENCE,
) = range(12)
F_COUNT = 12
# The torque mode's input per particle and joint: the command, the next command, its switch
# time (s from the call's start) and the applied torque; columns 0 and 3 come back as they
# are at the end, for the next call.
TORQUE_CMD, TORQUE_NEXT, TORQUE_SWITCH, TORQUE_APPLIED = range(4)


# Largest disagreement between the full step and the two half steps, as a fraction of
# 1 + |joint velocity in rad/s|, for which the extrapolated step is combined.
EXTRAPOLATION_TOLERANCE = 0.02
# Largest gap between a BDF2 step's result and its extrapolated state, in the same units,
# for which the next step is BDF2 again.
BDF2_TOLERANCE = 0.5
# Columns of a stage: the slot forces are evaluated at, the slot the update starts from
# (q_hat, v_hat), the slot written, the activation's source slot; then, as fractions of dt,
# beta, the times of evaluation, of the stimulation that drives the activation and of the
# new state, the activation's step, the heading at which the head's velocity is turned
# into the world (a fraction of the step's rotation), the weight of the energy rate; and
# whether the stage's forces are the ones recorded; whether beta is the lane's own (BDF2).
(
    S_EVAL,
    S_HAT,
    S_DST,
    S_ACT,
    S_BETA,
    S_T_EVAL,
    S_T_STIM,
    S_T_NEW,
    S_H_ACT,
    S_HEADING,
    S_ENERGY,
    S_RECORD,
    S_LANE_BETA,
) = range(13)
STAGES_EULER = np.array([[START, START, NEW, START, 1.0, 0.0, 0.0, 1.0, 1.0, 0.5, 1.0, 1.0, 0.0]])
STAGES_EXTRAPOLATED = np.array(
    [
        [START, START, MID, START, 0.5, 0.0, 0.0, 0.5, 0.5, 0.5, 0.5, 1.0, 0.0],
        [MID, MID, END, MID, 0.5, 0.5, 0.5, 1.0, 0.5, 0.5, 0.5, 0.0, 0.0],
        [START, START, NEW, START, 1.0, 0.0, 0.0, 1.0, 1.0, 0.5, 0.0, 0.0, 0.0],
    ]
)
# The stimulation at the step's middle drives the activation: second order too. Every lane
# has its own beta: 2h/3 for BDF2, h for a restart (see the rollout).
BDF2_STAGE = [MID, END, NEW, START, 2.0 / 3.0, 1.0, 0.5, 1.0, 1.0, 1.0, 1.0, 0.0, 1.0]
STAGES_BDF2 = np.array([BDF2_STAGE])
# The first step also evaluates the forces at the initial state, for the first record only:
# no activation step, no energy, its own result discarded.
STAGES_BDF2_FIRST = np.array(
    [[START, START, NEW, START, 1.0, 0.0, 0.0, 1.0, 0.0, 0.5, 0.0, 1.0, 0.0], BDF2_STAGE]
)


# The copies are inlined so that where their rows are constants at the call, LLVM sees
# them and vectorises (a row chosen at run time leaves the copy scalar).
@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def _copy_rows(arena, first, stop, src, dst, count):
    """Rows ``src`` .. ``src + count - 1`` into ``dst`` .. of records ``first`` .. ``stop - 1``."""
    for i in range(first, stop):
        for r_ in range(count):
            for b in range(LANES):
                arena[at(i, dst + r_) + b] = arena[at(i, src + r_) + b]


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def _copy_state(arena, nj, src, dst, tendons):
    """The head's pose and velocity, the joint angles and rates and, with ``tendons``, the
    fibres' lengths and velocities of slot ``src`` into slot ``dst``."""
    _copy_rows(arena, 0, 1, BASE + 3 * src, BASE + 3 * dst, 3)
    _copy_rows(arena, 0, 1, VB + 3 * src, VB + 3 * dst, 3)
    _copy_rows(arena, 1, nj + 1, THETA + src, THETA + dst, 1)
    _copy_rows(arena, 1, nj + 1, THETAD + src, THETAD + dst, 1)
    if tendons:
        _copy_rows(arena, 1, nj + 1, FIBRE + 2 * src, FIBRE + 2 * dst, 2)
        _copy_rows(arena, 1, nj + 1, FIBRE_V + 2 * src, FIBRE_V + 2 * dst, 2)


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _bdf2_predict(arena, lane, nj, na, dt, tendons):
    """The evaluation state (slot MID) and the history combination (slot END) of every
    lane's next step, from START and PREV, and its beta (`L_LANE_BETA`, s): BDF2 where the
    last step was smooth (weight 1), else one linearly implicit backward Euler step about
    the constant-velocity prediction (weight 0, a restart). Written as blends so the lanes
    vectorise."""
    for b in range(LANES):
        wb = lane[lane_at(L_SMOOTH) + b]
        lane[lane_at(L_WEIGHT) + b] = wb
        lane[lane_at(L_LANE_BETA) + b] = dt - wb * dt / 3.0
    for r_ in range(3):
        for b in range(LANES):
            wb = lane[lane_at(L_WEIGHT) + b]
            x_n = arena[at(0, BASE + 3 * START + r_) + b]
            step = x_n - arena[at(0, BASE + 3 * PREV + r_) + b]
            arena[at(0, BASE + 3 * END + r_) + b] = x_n + wb * step / 3.0
            arena[at(0, BASE + 3 * MID + r_) + b] = x_n + wb * step
            x_n = arena[at(0, VB + 3 * START + r_) + b]
            step = x_n - arena[at(0, VB + 3 * PREV + r_) + b]
            arena[at(0, VB + 3 * END + r_) + b] = x_n + wb * step / 3.0
            arena[at(0, VB + 3 * MID + r_) + b] = x_n + wb * step
    for b in range(LANES):
        wb = lane[lane_at(L_WEIGHT) + b]
        omega = arena[at(0, VB + 3 * START) + b]
        sm, cm = sin_cos_any(arena[at(0, BASE + 3 * START + 2) + b] + 0.5 * dt * omega)
        vx = arena[at(0, VB + 3 * START + 1) + b]
        vy = arena[at(0, VB + 3 * START + 2) + b]
        arena[at(0, BASE + 3 * MID) + b] += (1.0 - wb) * dt * (cm * vx - sm * vy)
        arena[at(0, BASE + 3 * MID + 1) + b] += (1.0 - wb) * dt * (sm * vx + cm * vy)
        arena[at(0, BASE + 3 * MID + 2) + b] += (1.0 - wb) * dt * omega
    for i in range(1, nj + 1):
        for b in range(LANES):
            wb = lane[lane_at(L_WEIGHT) + b]
            x_n = arena[at(i, THETA + START) + b]
            v_n = arena[at(i, THETAD + START) + b]
            step = x_n - arena[at(i, THETA + PREV) + b]
            arena[at(i, THETA + END) + b] = x_n + wb * step / 3.0
            arena[at(i, THETA + MID) + b] = x_n + wb * step + (1.0 - wb) * dt * v_n
            step = v_n - arena[at(i, THETAD + PREV) + b]
            arena[at(i, THETAD + END) + b] = v_n + wb * step / 3.0
            arena[at(i, THETAD + MID) + b] = v_n + wb * step
    if tendons:  # the fibres alike; their length falls at their shortening velocity
        for i in range(1, na + 1):
            for s in range(2):
                for b in range(LANES):
                    wb = lane[lane_at(L_WEIGHT) + b]
                    x_n = arena[at(i, FIBRE + 2 * START + s) + b]
                    v_n = arena[at(i, FIBRE_V + 2 * START + s) + b]
                    step = x_n - arena[at(i, FIBRE + 2 * PREV + s) + b]
                    arena[at(i, FIBRE + 2 * END + s) + b] = x_n + wb * step / 3.0
                    arena[at(i, FIBRE + 2 * MID + s) + b] = x_n + wb * step - (1.0 - wb) * dt * v_n
                    step = v_n - arena[at(i, FIBRE_V + 2 * PREV + s) + b]
                    arena[at(i, FIBRE_V + 2 * END + s) + b] = v_n + wb * step / 3.0
                    arena[at(i, FIBRE_V + 2 * MID + s) + b] = v_n + wb * step


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _fibres_evaluated(arena, na, ev, hat):
    """The fibres' lengths and velocities of slot ``ev`` into `FIBRE_EV`, `FIBRE_V_EV`, and
    their lengths of slot ``hat`` into `FIBRE_HAT`."""
    _copy_rows(arena, 1, na + 1, FIBRE + 2 * ev, FIBRE_EV, 2)
    _copy_rows(arena, 1, na + 1, FIBRE_V + 2 * ev, FIBRE_V_EV, 2)
    _copy_rows(arena, 1, na + 1, FIBRE + 2 * hat, FIBRE_HAT, 2)


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _evaluated_state(arena, nj, na, ev, prescribed_mode, two_pi_f, t):
    """Slot ``ev`` into the evaluation rows (`TH_EVAL`, `THD_EVAL`, `VB_EVAL`); in the
    prescribed mode the actuated joints take their wave at ``t`` first (and
    `QDD_PRESCRIBED` its acceleration)."""
    # BDF2's slot as a constant: copies between rows chosen at run time stay scalar.
    if ev == MID:
        _evaluated_rows(arena, nj, na, MID, prescribed_mode, two_pi_f, t)
    else:
        _evaluated_rows(arena, nj, na, ev, prescribed_mode, two_pi_f, t)


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def _evaluated_rows(arena, nj, na, ev, prescribed_mode, two_pi_f, t):
    """`_evaluated_state`'s work."""
    if prescribed_mode:
        for j in range(na):
            for b in range(LANES):
                th, thd, qdd = joint_wave_kernel(
                    arena[at(j + 1, WAVE_AMP) + b], arena[at(j + 1, WAVE_PHASE) + b], two_pi_f, t
                )
                arena[at(j + 1, THETA + ev) + b] = th
                arena[at(j + 1, THETAD + ev) + b] = thd
                arena[at(j + 1, QDD_PRESCRIBED) + b] = qdd
    _copy_rows(arena, 1, nj + 1, THETA + ev, TH_EVAL, 1)
    _copy_rows(arena, 1, nj + 1, THETAD + ev, THD_EVAL, 1)
    _copy_rows(arena, 0, 1, VB + 3 * ev, VB_EVAL, 3)


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _linearise(arena, work, lane, joints, nj, hat):
    """The joint torque at the new state, linearised about the evaluated one, and the
    armature: the motor's reflected inertia plus beta d + beta^2 k of the implicit terms;
    both into the solve's work (`W_TAU`, `W_ARMATURE`), rounded to its precision."""
    for i in range(1, nj + 1):
        armature = joints[i - 1, JOINT_ARMATURE]
        for b in range(LANES):
            beta = lane[lane_at(L_BETA) + b]
            th_hat = arena[at(i, THETA + hat) + b]
            thd_hat = arena[at(i, THETAD + hat) + b]
            stiff = arena[at(i, STIFF) + b]
            damp = arena[at(i, DAMP) + b]
            predicted = th_hat + beta * thd_hat - arena[at(i, TH_EVAL) + b]
            work[work_at(i, W_TAU) + b] = (
                arena[at(i, TAU_PHYS) + b]
                + arena[at(i, TAU_SHIFT) + b]
                - stiff * predicted
                - damp * (thd_hat - arena[at(i, THD_EVAL) + b])
            )
            work[work_at(i, W_ARMATURE) + b] = armature + beta * damp + beta * beta * stiff


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _update(arena, lane, nj, hat, dst, turn_fraction, prescribed, two_pi_f, t_new):
    """Slot ``dst`` from slot ``hat`` and the solve: velocities first, then positions with
    the new velocities. The head's velocity is turned into the world at the heading
    ``turn_fraction`` of the way through the step's rotation; prescribed joints take their
    wave at ``t_new``."""
    # BDF2's slots as constants: a loop whose stores and loads lie in rows chosen at run
    # time needs overlap checks, and stays scalar.
    if hat == END and dst == NEW:
        _update_rows(arena, lane, nj, END, NEW, turn_fraction, prescribed, two_pi_f, t_new)
    else:
        _update_rows(arena, lane, nj, hat, dst, turn_fraction, prescribed, two_pi_f, t_new)


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def _update_rows(arena, lane, nj, hat, dst, turn_fraction, prescribed, two_pi_f, t_new):
    """`_update`'s work."""
    for b in range(LANES):
        beta = lane[lane_at(L_BETA) + b]
        for r_ in range(3):
            arena[at(0, VB + 3 * dst + r_) + b] = (
                arena[at(0, VB + 3 * hat + r_) + b] + beta * arena[at(0, BASE_ACC + r_) + b]
            )
        omega = arena[at(0, VB + 3 * dst) + b]
        vx = arena[at(0, VB + 3 * dst + 1) + b]
        vy = arena[at(0, VB + 3 * dst + 2) + b]
        sm, cm = sin_cos_any(arena[at(0, BASE + 3 * hat + 2) + b] + turn_fraction * beta * omega)
        arena[at(0, BASE + 3 * dst) + b] = arena[at(0, BASE + 3 * hat) + b] + beta * (
            cm * vx - sm * vy
        )
        arena[at(0, BASE + 3 * dst + 1) + b] = arena[at(0, BASE + 3 * hat + 1) + b] + beta * (
            sm * vx + cm * vy
        )
        arena[at(0, BASE + 3 * dst + 2) + b] = arena[at(0, BASE + 3 * hat + 2) + b] + beta * omega
    for j in range(nj):
        i = j + 1
        if prescribed[j]:
            for b in range(LANES):
                th, thd, _ = joint_wave_kernel(
                    arena[at(i, WAVE_AMP) + b], arena[at(i, WAVE_PHASE) + b], two_pi_f, t_new
                )
                arena[at(i, THETA + dst) + b] = th
                arena[at(i, THETAD + dst) + b] = thd
        else:
            for b in range(LANES):
                beta = lane[lane_at(L_BETA) + b]
                thd = arena[at(i, THETAD + hat) + b] + beta * arena[at(i, THETADD) + b]
                arena[at(i, THETAD + dst) + b] = thd
                arena[at(i, THETA + dst) + b] = arena[at(i, THETA + hat) + b] + beta * thd


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _update_fibres(arena, lane, joints, na, dst, w, v_rel, types):
    """The fibres of slot ``dst`` once the joints' new state is known: each unit's new
    length gives the fibre's change A + B Delta (`salamuscle.model.tendon`), which Newton's
    method then balances against the tendon at that length; its velocity follows from the
    length it started from (`FIBRE_HAT`). A rigid unit's fibre is the unit itself."""
    for j in range(na):
        i = j + 1
        d = joints[j, JOINT_REST_LENGTH]
        for b in range(LANES):
            beta = lane[lane_at(L_BETA) + b]
            r = arena[at(i, ARM_R) + b]
            s_new, c_new = sin_cos(arena[at(i, THETA + dst) + b])
            tan_half = s_new / (1.0 + c_new)
            rigid = arena[at(i, TENDON_SLACK) + b] <= 0.0
            v_mtu = length_rate_kernel(tan_half, r) * arena[at(i, THETAD + dst) + b]
            lengths = muscle_lengths_kernel(tan_half, d, r)
            slack = arena[at(i, TENDON_SLACK) + b]
            for s in range(2):
                l_mtu = lengths[s]
                linear = (
                    arena[at(i, FIBRE_EV + s) + b]
                    + arena[at(i, MTU_A + s) + b]
                    + arena[at(i, MTU_B + s) + b] * (l_mtu - arena[at(i, MTU_L_EV + s) + b])
                )
                fibre = balanced_fibre_kernel(
                    types,
                    arena[at(i, ACT_USED + s) + b],
                    arena[at(i, ACT_FAST_USED + s) + b],
                    arena[at(i, FAST_FRACTION) + b],
                    l_mtu,
                    linear,
                    arena[at(i, FIBRE_HAT + s) + b],
                    beta,
                    arena[at(i, F_MAX) + b],
                    arena[at(i, L_OPT) + b],
                    slack if not rigid else 1.0,
                    w,
                    v_rel,
                )
                velocity = (arena[at(i, FIBRE_HAT + s) + b] - fibre) / beta
                side_v = v_mtu if s == 0 else -v_mtu
                arena[at(i, FIBRE + 2 * dst + s) + b] = l_mtu if rigid else fibre
                arena[at(i, FIBRE_V + 2 * dst + s) + b] = side_v if rigid else velocity


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _extrapolate_rows(arena, lane, first, stop, half, full, dst):
    """Row ``dst`` = 2 ``half`` - ``full`` (Richardson) in lanes flagged `L_COMBINE`, else
    ``half``, in records ``first`` .. ``stop - 1``."""
    for i in range(first, stop):
        for b in range(LANES):
            y_half = arena[at(i, half) + b]
            y_full = arena[at(i, full) + b]
            combined = 2.0 * y_half - y_full
            arena[at(i, dst) + b] = combined if lane[lane_at(L_COMBINE) + b] != 0.0 else y_half


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _hold_stimulation(arena, p_first, n_particles, stim_in):
    """Each particle's held stimulation into the rows `STIM`, which `forces.stimulate` then
    leaves as they are for the call (`STIM_HELD`)."""
    for j in range(stim_in.shape[1]):
        for s in range(2):
            for b in range(BLOCK):
                p = min(p_first + b, n_particles - 1)
                arena[at(j + 1, STIM + s) + b] = stim_in[p, j, s]


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def _head_finite(arena, lane):
    """`L_FINITE`: 1.0 where the head's position in slot START is finite, else 0.0."""
    for b in range(LANES):
        x = arena[at(0, BASE + 3 * START) + b]
        y = arena[at(0, BASE + 3 * START + 1) + b]
        lane[lane_at(L_FINITE) + b] = 1.0 if math.isfinite(x) and math.isfinite(y) else 0.0


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def _end_one_step(arena, lane, nj, na, bdf2, k, tendons, types):
    """`_end_step` of BDF2 and Euler, whose result is slot NEW: one pass over the joints
    moves each joint's state on and checks it, so that its rows are read once a step.

    BDF2: a step is smooth when it lands near its extrapolated state; after one that is not
    (a muscle crossing the kink of its force-velocity curve, a stop engaging), the history
    would carry the jump on: restart. y_n goes into PREV."""
    if bdf2:
        for b in range(LANES):
            smooth = lane[lane_at(L_SMOOTH) + b]
            lane[lane_at(L_WAS_SMOOTH) + b] = smooth if k > 0 else 0.0
            lane[lane_at(L_SMOOTH) + b] = 1.0
        _copy_rows(arena, 0, 1, BASE + 3 * START, BASE + 3 * PREV, 3)
        _copy_rows(arena, 0, 1, VB + 3 * START, VB + 3 * PREV, 3)
    _copy_rows(arena, 0, 1, BASE + 3 * NEW, BASE + 3 * START, 3)
    _copy_rows(arena, 0, 1, VB + 3 * NEW, VB + 3 * START, 3)
    _head_finite(arena, lane)
    for i in range(1, nj + 1):
        for b in range(LANES):
            th_new = arena[at(i, THETA + NEW) + b]
            thd_new = arena[at(i, THETAD + NEW) + b]
            if bdf2:
                gap = abs(thd_new - arena[at(i, THETAD + MID) + b])
                rough = gap > BDF2_TOLERANCE * (1.0 + abs(thd_new))
                restart = rough and lane[lane_at(L_WAS_SMOOTH) + b] != 0.0
                lane[lane_at(L_SMOOTH) + b] = 0.0 if restart else lane[lane_at(L_SMOOTH) + b]
                arena[at(i, THETA + PREV) + b] = arena[at(i, THETA + START) + b]
                arena[at(i, THETAD + PREV) + b] = arena[at(i, THETAD + START) + b]
            arena[at(i, THETA + START) + b] = th_new
            arena[at(i, THETAD + START) + b] = thd_new
            # abs(NaN) < pi is False: no isfinite call needed.
            inside = abs(th_new) < math.pi
            lane[lane_at(L_FINITE) + b] = lane[lane_at(L_FINITE) + b] if inside else 0.0
    if tendons:
        if bdf2:
            _copy_rows(arena, 1, nj + 1, FIBRE + 2 * START, FIBRE + 2 * PREV, 2)
            _copy_rows(arena, 1, nj + 1, FIBRE_V + 2 * START, FIBRE_V + 2 * PREV, 2)
        _copy_rows(arena, 1, nj + 1, FIBRE + 2 * NEW, FIBRE + 2 * START, 2)
        _copy_rows(arena, 1, nj + 1, FIBRE_V + 2 * NEW, FIBRE_V + 2 * START, 2)
    _copy_rows(arena, 1, na + 1, ACT + 2 * NEW, ACT + 2 * START, 2)
    if types:
        _copy_rows(arena, 1, na + 1, ACT_FAST + 2 * NEW, ACT_FAST + 2 * START, 2)


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def _end_extrapolated(arena, lane, nj, na, types):
    """`_end_step` of the extrapolated integrator: 2 y_{h/2} - y_h into slot START where
    the two solutions agree, else the half steps' (slot END)."""
    # Where the two solutions disagree by far more than a smooth step allows (a muscle
    # crossing the kink of its force-velocity curve, a stop engaging), extrapolating
    # would amplify the disagreement: keep the two half steps.
    for b in range(LANES):
        lane[lane_at(L_COMBINE) + b] = 1.0
    for i in range(1, nj + 1):
        for b in range(LANES):
            thd_half = arena[at(i, THETAD + END) + b]
            gap = abs(thd_half - arena[at(i, THETAD + NEW) + b])
            apart = gap > EXTRAPOLATION_TOLERANCE * (1.0 + abs(thd_half))
            lane[lane_at(L_COMBINE) + b] = 0.0 if apart else lane[lane_at(L_COMBINE) + b]
    for r_ in range(3):
        _extrapolate_rows(
            arena, lane, 0, 1, BASE + 3 * END + r_, BASE + 3 * NEW + r_, BASE + 3 * START + r_
        )
        _extrapolate_rows(
            arena, lane, 0, 1, VB + 3 * END + r_, VB + 3 * NEW + r_, VB + 3 * START + r_
        )
    _extrapolate_rows(arena, lane, 1, nj + 1, THETA + END, THETA + NEW, THETA + START)
    _extrapolate_rows(arena, lane, 1, nj + 1, THETAD + END, THETAD + NEW, THETAD + START)
    _copy_rows(arena, 1, na + 1, ACT + 2 * END, ACT + 2 * START, 2)
    if types:
        _copy_rows(arena, 1, na + 1, ACT_FAST + 2 * END, ACT_FAST + 2 * START, 2)
    _head_finite(arena, lane)
    for i in range(1, nj + 1):
        for b in range(LANES):
            inside = abs(arena[at(i, THETA + START) + b]) < math.pi
            lane[lane_at(L_FINITE) + b] = lane[lane_at(L_FINITE) + b] if inside else 0.0


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _end_step(arena, lane, nj, na, integrator, k, ok, failed_at, rec, tendons, types):
    """The step's result into slot START (and y_n into PREV for BDF2); lanes whose state
    stopped being finite are marked and restarted from rest."""
    if integrator == INTEGRATOR_EXTRAPOLATED:
        _end_extrapolated(arena, lane, nj, na, types)
    else:
        _end_one_step(arena, lane, nj, na, integrator == INTEGRATOR_BDF2, k, tendons, types)
    for b in range(BLOCK):
        if ok[b] and lane[lane_at(L_FINITE) + b] == 0.0:
            ok[b] = False
            failed_at[b] = rec
            # Restart the lane from rest so its numbers stay harmless; its records from
            # here on are overwritten with NaN at the end.
            for slot in (START, PREV):
                for r_ in range(3):
                    arena[at(0, BASE + 3 * slot + r_) + b] = 0.0
                    arena[at(0, VB + 3 * slot + r_) + b] = 0.0
                for i in range(1, nj + 1):
                    arena[at(i, THETA + slot) + b] = 0.0
                    arena[at(i, THETAD + slot) + b] = 0.0
                    for s in range(2):  # a fibre at its optimum, at rest
                        arena[at(i, FIBRE + 2 * slot + s) + b] = arena[at(i, L_OPT) + b]
                        arena[at(i, FIBRE_V + 2 * slot + s) + b] = 0.0


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _watch(arena, lane, joints, nj, dt):
    """The run's watches over the new state (slot START), in one pass over the joints.

    Limits: add the step to every joint's time beyond its stop (`STOP_TIME`) where it is
    beyond it, and widen the joint's range (`THETA_MIN`, `THETA_MAX`).

    Step-rate oscillation: count the steps in which some joint's rate zigzags at the step
    rate: its change over the step reverses the last one's and the second difference
    exceeds `BDF2_TOLERANCE` (1 + |rate|), the restart guard's measure; keep each lane's
    longest run of such steps (`L_ZIG_LONGEST`). A crossing of the force-velocity kink or a
    stop engaging zigzags for a few steps; a run that lasts
    (`salamuscle.simulate.RINGING_TIME`) is an oscillation of the integrator, not of the
    body."""
    for b in range(LANES):
        lane[lane_at(L_ZIG_RUN) + b] += 1.0
        lane[lane_at(L_ZIGGED) + b] = 0.0
    for i in range(1, nj + 1):
        limit = joints[i - 1, JOINT_LIMIT]
        for b in range(LANES):
            th = arena[at(i, THETA + START) + b]
            arena[at(i, STOP_TIME) + b] += dt if abs(th) > limit else 0.0
            low = arena[at(i, THETA_MIN) + b]
            high = arena[at(i, THETA_MAX) + b]
            arena[at(i, THETA_MIN) + b] = th if th < low else low
            arena[at(i, THETA_MAX) + b] = th if th > high else high
            v_new = arena[at(i, THETAD + START) + b]
            change = v_new - arena[at(i, ZIG_V) + b]
            last = arena[at(i, ZIG_D) + b]
            zig = change * last < 0.0 and abs(change - last) > BDF2_TOLERANCE * (1.0 + abs(v_new))
            lane[lane_at(L_ZIGGED) + b] = 1.0 if zig else lane[lane_at(L_ZIGGED) + b]
            arena[at(i, ZIG_V) + b] = v_new
            arena[at(i, ZIG_D) + b] = change
    for b in range(LANES):
        run = lane[lane_at(L_ZIG_RUN) + b] if lane[lane_at(L_ZIGGED) + b] != 0.0 else 0.0
        lane[lane_at(L_ZIG_RUN) + b] = run
        longest = lane[lane_at(L_ZIG_LONGEST) + b]
        lane[lane_at(L_ZIG_LONGEST) + b] = run if run > longest else longest


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _points(links, arena, lane):
    """World positions (`POINT_X`, `POINT_Y` of records 0 .. n_links) of the snout tip,
    every joint and the tail tip in slot START, and the head's velocity in the world frame
    (`L_BASE_VX`, `L_BASE_VY`): the links' headings come from composing the joint rotations
    (`ROT_COS`, `ROT_SIN`), which must be those of slot START."""
    for b in range(LANES):
        s, c = sin_cos_any(arena[at(0, BASE + 3 * START + 2) + b])
        lane[lane_at(L_HEAD_COS) + b] = c
        lane[lane_at(L_HEAD_SIN) + b] = s
        # Here, over the lanes, the sine vectorises; in `_record`'s loop over particles not.
        vx = arena[at(0, VB + 3 * START + 1) + b]
        vy = arena[at(0, VB + 3 * START + 2) + b]
        lane[lane_at(L_BASE_VX) + b] = c * vx - s * vy
        lane[lane_at(L_BASE_VY) + b] = s * vx + c * vy
        arena[at(0, POINT_X) + b] = arena[at(0, BASE + 3 * START) + b]
        arena[at(0, POINT_Y) + b] = arena[at(0, BASE + 3 * START + 1) + b]
    for i in range(links.shape[0]):
        length = links[i, LINK_LENGTH]
        for b in range(LANES):
            c = lane[lane_at(L_HEAD_COS) + b]
            s = lane[lane_at(L_HEAD_SIN) + b]
            if i > 0:  # heading_i = heading_{i-1} - theta_{i-1}
                ct = arena[at(i, ROT_COS) + b]
                st = -arena[at(i, ROT_SIN) + b]
                c, s = c * ct + s * st, s * ct - c * st
                lane[lane_at(L_HEAD_COS) + b] = c
                lane[lane_at(L_HEAD_SIN) + b] = s
            arena[at(i + 1, POINT_X) + b] = arena[at(i, POINT_X) + b] - length * c
            arena[at(i + 1, POINT_Y) + b] = arena[at(i, POINT_Y) + b] - length * s


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _record(p0, n_particles, rec, links, arena, lane, outputs, types):
    """Write the state of slot START and the last force evaluation as record ``rec`` of
    the block's particles p0 .. p0 + BLOCK - 1 that exist. ``outputs`` holds the `rollout`'s
    ``out_base`` .. ``out_energy_rate``."""
    (
        out_base,
        out_base_vel,
        out_theta,
        out_thetad,
        out_points,
        out_stim,
        out_act,
        out_len,
        out_vel,
        out_force,
        out_torque,
        out_energy_rate,
    ) = outputs
    nj = out_theta.shape[2]
    _points(links, arena, lane)
    for b in range(BLOCK):
        p = p0 + b
        if p >= n_particles:
            continue
        for i in range(nj + 2):
            out_points[p, rec, i, 0] = arena[at(i, POINT_X) + b]
            out_points[p, rec, i, 1] = arena[at(i, POINT_Y) + b]
        out_base_vel[p, rec, 0] = lane[lane_at(L_BASE_VX) + b]
        out_base_vel[p, rec, 1] = lane[lane_at(L_BASE_VY) + b]
        out_base_vel[p, rec, 2] = arena[at(0, VB + 3 * START) + b]
        for r_ in range(3):
            out_base[p, rec, r_] = arena[at(0, BASE + 3 * START + r_) + b]
        for j in range(nj):
            out_theta[p, rec, j] = arena[at(j + 1, THETA + START) + b]
            out_thetad[p, rec, j] = arena[at(j + 1, THETAD + START) + b]
        if out_torque.shape[1] > 0:
            for j in range(nj):
                out_torque[p, rec, j] = arena[at(j + 1, TAU_PHYS) + b]
        if out_act.shape[1] > 0:
            for j in range(out_act.shape[2]):
                for s in range(2):
                    out_stim[p, rec, j, s] = arena[at(j + 1, STIM + s) + b]
                    act = arena[at(j + 1, ACT_USED + s) + b]
                    if types:  # the populations' activations, weighted by their shares
                        fast = arena[at(j + 1, FAST_FRACTION) + b]
                        act = (1.0 - fast) * act + fast * arena[at(j + 1, ACT_FAST_USED + s) + b]
                    out_act[p, rec, j, s] = act
                    out_len[p, rec, j, s] = arena[at(j + 1, LENGTH + s) + b]
                    out_vel[p, rec, j, s] = arena[at(j + 1, VELOCITY + s) + b]
                    out_force[p, rec, j, s] = arena[at(j + 1, FORCE + s) + b]
                    out_energy_rate[p, rec, j, s] = arena[at(j + 1, ENERGY_RATE + s) + b]


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _load_block(
    arena, lane, p_first, n_particles, joints, muscles, time_lag, wave_in, torque_in, q0, v0, a0, w
):
    """The initial state and parameters of the block's particles into slots START and
    PREV (lanes past the last particle repeat it). A unit with a tendon keeps its optimum
    length l_opt as a whole (`salamuscle.model.tendon`): `L_OPT` holds its fibre's, and its fibre
    starts where the passive unit rests, at force-length width ``w``."""
    nj = joints.shape[0]
    na = muscles.shape[1]
    for b in range(BLOCK):
        p = min(p_first + b, n_particles - 1)
        phi = q0[p, 2]
        for r_ in range(3):
            arena[at(0, BASE + 3 * START + r_) + b] = q0[p, r_]
        arena[at(0, VB + 3 * START) + b] = v0[p, 2]
        arena[at(0, VB + 3 * START + 1) + b] = math.cos(phi) * v0[p, 0] + math.sin(phi) * v0[p, 1]
        arena[at(0, VB + 3 * START + 2) + b] = -math.sin(phi) * v0[p, 0] + math.cos(phi) * v0[p, 1]
        for j in range(nj):
            arena[at(j + 1, THETA + START) + b] = q0[p, 3 + j]
            arena[at(j + 1, THETAD + START) + b] = v0[p, 3 + j]
            arena[at(j + 1, ZIG_V) + b] = v0[p, 3 + j]
            arena[at(j + 1, ZIG_D) + b] = 0.0
            arena[at(j + 1, THETA_MIN) + b] = q0[p, 3 + j]
            arena[at(j + 1, THETA_MAX) + b] = q0[p, 3 + j]
        for j in range(na):
            i = j + 1
            arena[at(i, F_MAX) + b] = muscles[p, j, MUSCLE_F_MAX]
            fibre_opt, slack = unit_lengths_kernel(
                muscles[p, j, MUSCLE_L_OPT], muscles[p, j, MUSCLE_TENDON_RATIO]
            )
            arena[at(i, L_OPT) + b] = fibre_opt
            arena[at(i, TENDON_SLACK) + b] = slack
            r = muscles[p, j, MUSCLE_R]
            arena[at(i, ARM_R) + b] = r
            arena[at(i, TISSUE_K) + b] = muscles[p, j, MUSCLE_TISSUE_K]
            arena[at(i, TISSUE_C) + b] = muscles[p, j, MUSCLE_TISSUE_C]
            arena[at(i, WAVE_AMP) + b] = wave_in[p, j, 0]
            arena[at(i, WAVE_PHASE) + b] = wave_in[p, j, 1]
            arena[at(i, TAU_CMD) + b] = torque_in[p, j, TORQUE_CMD]
            arena[at(i, TAU_NEXT) + b] = torque_in[p, j, TORQUE_NEXT]
            arena[at(i, T_SWITCH) + b] = torque_in[p, j, TORQUE_SWITCH]
            arena[at(i, TAU_APPLIED) + b] = torque_in[p, j, TORQUE_APPLIED]
            arena[at(i, FAST_FRACTION) + b] = muscles[p, j, MUSCLE_FAST_FRACTION]
            for s in range(2):
                arena[at(i, ACT + 2 * START + s) + b] = a0[p, j, s]
                arena[at(i, ACT_FAST + 2 * START + s) + b] = a0[p, j, s]
            # The muscle lengths before the first step, for finite-difference velocities.
            l_left, l_right = muscle_lengths_kernel(
                math.tan(0.5 * q0[p, 3 + j]), joints[j, JOINT_REST_LENGTH], r
            )
            arena[at(i, LENGTH_PREV) + b] = l_left
            arena[at(i, LENGTH_PREV + 1) + b] = l_right
            for s, l_mtu in enumerate((l_left, l_right)):
                rest = passive_fibre_length_kernel(l_mtu, fibre_opt, slack, w)
                arena[at(i, FIBRE + 2 * START + s) + b] = l_mtu if slack <= 0.0 else rest
                arena[at(i, FIBRE_V + 2 * START + s) + b] = 0.0
        lane[lane_at(L_LAG) + b] = time_lag[p]
        lane[lane_at(L_ZIG_RUN) + b] = 0.0
        lane[lane_at(L_ZIG_LONGEST) + b] = 0.0
    # A restart blends in the previous state with weight zero: it must be finite.
    _copy_state(arena, nj, START, PREV, True)


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _forces(
    mode,
    joints,
    gains,
    na,
    arena,
    lane,
    w,
    v_rel,
    two_pi_f,
    t,
    use_fd,
    energy_model,
    slow_fraction,
    clamp,
    energy_h,
    consistent,
    tendons,
    types,
):
    """`joint_rotations` and `joint_torques` at the evaluation rows, and the muscles' energy
    rates where an energy model is chosen (``energy_model`` >= 0)."""
    nj = joints.shape[0]
    joint_rotations(arena, nj)
    joint_torques(
        mode,
        joints,
        gains,
        na,
        arena,
        lane,
        w,
        v_rel,
        two_pi_f,
        t,
        use_fd,
        consistent,
        tendons,
        types,
    )
    if mode == MODE_MUSCLE and energy_model >= 0:
        energy_rates(
            energy_model, na, arena, w, v_rel, slow_fraction, clamp, energy_h, tendons, types
        )


@njit(cache=True, parallel=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def rollout(
    links,
    joints,
    muscles,
    time_lag,
    wave_in,
    torque_in,
    onsets,
    duty,
    table,
    gains,
    q0,
    v0,
    a0,
    iset,
    fset,
    out_base,
    out_base_vel,
    out_theta,
    out_thetad,
    out_points,
    out_stim,
    out_act,
    out_len,
    out_vel,
    out_force,
    out_torque,
    out_energy_rate,
    out_energy,
    out_stop_time,
    out_angle_range,
    out_ok,
    out_step_oscillation,
    cpg_pairs,
    cpg_nodes,
    cpg_edges,
    cpg_state,
    out_osc,
    stim_in,
    tendons,
    types,
    cpg,
):
    """Simulate ``P = muscles.shape[0]`` particles for ``iset[I_N_STEPS]`` steps, `BLOCK`
    particles at a time in SIMD lanes, blocks in parallel.

    ``a0`` (P, n_actuated, 2) holds the muscles' activation at the start and, in place,
    at the end (the slow fibres' with fibre types).

    Records every ``iset[I_RECORD_EVERY]`` steps (and the last state) into the ``out_*``
    arrays; ``out_stim`` .. ``out_energy_rate`` may have zero time length to skip muscle
    recording. Over the whole run, ``out_stop_time`` (P, n_joints) holds each joint's time
    beyond its stop (s) and ``out_angle_range`` (P, n_joints, 2) its smallest and largest
    angle (rad). ``out_ok[p]`` is False when particle p's state stopped being finite (its
    later records are NaN); ``out_step_oscillation[p]`` is its longest run of steps in which
    a joint rate zigzagged at the step rate (s, `_watch`).

    With ``cpg`` (`salamuscle.model.cpg`, `salamuscle.engine.oscillators`), the muscles'
    stimulation comes from each particle's oscillators: ``cpg_pairs`` (E, 2) the couplings'
    (target, source), ``cpg_nodes`` (P, N, 4) and ``cpg_edges`` (P, E, 2) their parameters,
    ``cpg_state`` (P, N, 3) their state, at the start and (in place) at the end; ``duty``
    the joints' duty cycles; ``out_osc`` (P, T, N, 2) records phase and amplitude (zero
    time length: not recorded). With the held stimulation (`STIM_HELD`), each particle's
    muscles are stimulated by ``stim_in`` (P, n_actuated, 2) over the whole call, without
    its time lag: a controller's action held over its period.

    ``tendons`` (muscle-tendon units, `salamuscle.model.tendon`), ``types`` (slow and
    fast fibres, `salamuscle.model.fibres`) and ``cpg`` are meant as compile-time
    constants: call the compiled variant `specialised_rollout` gives for them, in which the
    branches of the features that are off are pruned, so that an option that is off costs
    nothing.
    """
    n_particles = muscles.shape[0]
    n_links = links.shape[0]
    nj = n_links - 1
    na = muscles.shape[1]
    dt = fset[F_DT]
    n_steps = iset[I_N_STEPS]
    record_every = iset[I_RECORD_EVERY]
    mode = iset[I_MODE]
    integrator = iset[I_INTEGRATOR]
    held = iset[I_STIM] == STIM_HELD
    euler_activation = iset[I_EULER_ACTIVATION] != 0
    velocity_fd = iset[I_VELOCITY_FD] != 0
    energy_model = iset[I_ENERGY_MODEL]
    clamp = iset[I_CLAMP] != 0
    consistent = iset[I_CONSISTENT_ARM] != 0
    w = fset[F_W]
    v_rel = fset[F_V_REL]
    two_pi_f = 2.0 * math.pi * fset[F_WAVE_FREQUENCY]
    slow_fraction = fset[F_SLOW_FRACTION]
    n_rec = out_base.shape[1]
    muscle_records = out_act.shape[1] > 0
    # A BDF2 record evaluates the forces at y_k for the records only; without torque or
    # muscle records it is skipped, unless finite-difference velocities need its lengths.
    forces_recorded = out_torque.shape[1] > 0 or muscle_records or velocity_fd
    stimulation = (
        iset[I_STIM],
        onsets,
        duty,
        fset[F_FREQUENCY],
        fset[F_AMPLITUDE],
        table,
        fset[F_TABLE_T0],
        fset[F_TABLE_DT],
    )
    outputs = (
        out_base,
        out_base_vel,
        out_theta,
        out_thetad,
        out_points,
        out_stim,
        out_act,
        out_len,
        out_vel,
        out_force,
        out_torque,
        out_energy_rate,
    )
    prescribed_mode = mode == MODE_PRESCRIBED
    prescribed = np.zeros(nj, dtype=np.bool_)
    if integrator == INTEGRATOR_EXTRAPOLATED:
        stages_first = STAGES_EXTRAPOLATED
        stages_next = STAGES_EXTRAPOLATED
    elif integrator == INTEGRATOR_BDF2:
        # Without force records the first record needs no forces at the initial state.
        stages_first = STAGES_BDF2_FIRST if forces_recorded or prescribed_mode else STAGES_BDF2
        stages_next = STAGES_BDF2
    else:
        stages_first = STAGES_EULER
        stages_next = STAGES_EULER
    if prescribed_mode:
        prescribed[:na] = True
    n_blocks = (n_particles + BLOCK - 1) // BLOCK
    n_osc = cpg_nodes.shape[1]
    n_edges = cpg_pairs.shape[0]
    convergence = fset[F_CPG_CONVERGENCE]
    osc_records = out_osc.shape[1] > 0
    for blk in prange(n_blocks):
        p_first = blk * BLOCK
        arena = new_arena(n_links)
        work = new_work(n_links)
        lane = new_lanes()
        _load_block(
            arena,
            lane,
            p_first,
            n_particles,
            joints,
            muscles,
            time_lag,
            wave_in,
            torque_in,
            q0,
            v0,
            a0,
            w,
        )
        osc = np.zeros(OSC_ROWS * n_osc * BLOCK)
        edge = np.zeros(EDGE_ROWS * n_edges * BLOCK)
        if cpg:
            load_oscillators(osc, edge, lane, p_first, n_particles, cpg_nodes, cpg_edges, cpg_state)
        if held:
            _hold_stimulation(arena, p_first, n_particles, stim_in)
        ok = np.ones(BLOCK, dtype=np.bool_)
        failed_at = np.full(BLOCK, n_rec, dtype=np.int64)
        rec = 0
        for k in range(n_steps + 1):
            stages = stages_first if k == 0 else stages_next
            recording = k % record_every == 0 or k == n_steps
            if integrator == INTEGRATOR_BDF2 and (k > 0 or stages_first.shape[0] == 1):
                # The step's forces were evaluated at a prediction of y_k: the recorded ones
                # are those of y_k itself (the prescribed torque stays the predicted one's).
                # The first record is made here when the first step has no stage of its own.
                if recording:
                    _evaluated_state(arena, nj, na, START, False, two_pi_f, k * dt)
                    if forces_recorded:
                        if tendons:
                            _fibres_evaluated(arena, na, START, START)
                        _copy_rows(arena, 1, na + 1, ACT + 2 * START, ACT_EVAL, 2)
                        if types:
                            _copy_rows(arena, 1, na + 1, ACT_FAST + 2 * START, ACT_FAST_EVAL, 2)
                        # The stimulation recorded is that at t_k; it and the energy rates
                        # reach only the muscles' records.
                        if mode == MODE_MUSCLE and muscle_records:
                            if cpg:
                                stimulate_oscillators(arena, osc, n_osc, duty, 0.0)
                            else:
                                stimulate(arena, lane, na, stimulation, k * dt)
                        _forces(
                            mode,
                            joints,
                            gains,
                            na,
                            arena,
                            lane,
                            w,
                            v_rel,
                            two_pi_f,
                            k * dt,
                            False,
                            energy_model if muscle_records else -1,
                            slow_fraction,
                            clamp,
                            0.0,
                            consistent,
                            tendons,
                            types,
                        )
                        if prescribed_mode:
                            _copy_rows(arena, 1, na + 1, TAU_OUT, TAU_PHYS, 1)
                    else:  # the points need the rotations at y_k
                        joint_rotations(arena, nj)
                    _record(p_first, n_particles, rec, links, arena, lane, outputs, types)
                    if cpg and osc_records:
                        record_oscillators(osc, n_osc, p_first, n_particles, rec, out_osc)
                    rec += 1
                if k == n_steps:
                    break
            if mode == MODE_TORQUE and k < n_steps:
                motor_step(arena, na, k * dt, dt, fset[F_MOTOR_DECAY], fset[F_MOTOR_MEAN])
            if integrator == INTEGRATOR_BDF2:
                _bdf2_predict(arena, lane, nj, na, dt, tendons)
            if cpg:
                start_step(osc, n_osc, edge, cpg_pairs, convergence, arena, joints)
            for stage in range(stages.shape[0]):
                ev = int(stages[stage, S_EVAL])
                hat = int(stages[stage, S_HAT])
                dst = int(stages[stage, S_DST])
                src_act = int(stages[stage, S_ACT])
                lane_beta_stage = stages[stage, S_LANE_BETA] != 0.0
                for b in range(LANES):
                    own = lane[lane_at(L_LANE_BETA) + b]
                    lane[lane_at(L_BETA) + b] = (
                        own if lane_beta_stage else stages[stage, S_BETA] * dt
                    )
                t = (k + stages[stage, S_T_EVAL]) * dt
                t_stim = (k + stages[stage, S_T_STIM]) * dt
                energy_h = stages[stage, S_ENERGY] * dt
                _evaluated_state(arena, nj, na, ev, prescribed_mode, two_pi_f, t)
                if tendons:
                    _fibres_evaluated(arena, na, ev, hat)
                # Stimulation and activation (exact update, the stimulation held over the
                # activation's step).
                _copy_rows(arena, 1, na + 1, ACT + 2 * src_act, ACT_EVAL, 2)
                if types:
                    _copy_rows(arena, 1, na + 1, ACT_FAST + 2 * src_act, ACT_FAST_EVAL, 2)
                if mode == MODE_MUSCLE:
                    if cpg:
                        stimulate_oscillators(arena, osc, n_osc, duty, t_stim - k * dt)
                    else:
                        stimulate(arena, lane, na, stimulation, t_stim)
                    activate(arena, na, euler_activation, stages[stage, S_H_ACT] * dt, types)
                _copy_rows(arena, 1, na + 1, ACT_EVAL, ACT + 2 * dst, 2)
                if types:
                    _copy_rows(arena, 1, na + 1, ACT_FAST_EVAL, ACT_FAST + 2 * dst, 2)
                needs_rates = energy_h > 0.0 or stages[stage, S_RECORD] != 0.0
                _forces(
                    mode,
                    joints,
                    gains,
                    na,
                    arena,
                    lane,
                    w,
                    v_rel,
                    two_pi_f,
                    t,
                    velocity_fd and k > 0,
                    energy_model if needs_rates else -1,
                    slow_fraction,
                    clamp,
                    energy_h,
                    consistent,
                    tendons,
                    types,
                )
                _linearise(arena, work, lane, joints, nj, hat)
                accelerations(links, prescribed, arena, work)
                if prescribed_mode:
                    _copy_rows(arena, 1, na + 1, TAU_OUT, TAU_PHYS, 1)
                if stages[stage, S_RECORD] != 0.0:
                    if recording:
                        _record(p_first, n_particles, rec, links, arena, lane, outputs, types)
                        if cpg and osc_records:
                            record_oscillators(osc, n_osc, p_first, n_particles, rec, out_osc)
                        rec += 1
                    if k == n_steps:
                        break
                _update(
                    arena,
                    lane,
                    nj,
                    hat,
                    dst,
                    stages[stage, S_HEADING],
                    prescribed,
                    two_pi_f,
                    (k + stages[stage, S_T_NEW]) * dt,
                )
                if tendons:
                    _update_fibres(arena, lane, joints, na, dst, w, v_rel, types)
            if k == n_steps:
                break
            _end_step(arena, lane, nj, na, integrator, k, ok, failed_at, rec, tendons, types)
            _watch(arena, lane, joints, nj, dt)
            if cpg:
                end_step(osc, n_osc, edge, cpg_pairs, convergence, arena, joints, dt)
        if cpg:
            store_oscillators(osc, p_first, n_particles, cpg_state)
        for b in range(BLOCK):
            p = p_first + b
            if p >= n_particles:
                continue
            out_ok[p] = ok[b]
            out_step_oscillation[p] = lane[lane_at(L_ZIG_LONGEST) + b] * dt
            for j in range(na):
                for s in range(2):
                    out_energy[p, j, s] = arena[at(j + 1, ENERGY + s) + b]
                    a0[p, j, s] = arena[at(j + 1, ACT + 2 * START + s) + b]
                if mode == MODE_TORQUE:
                    torque_in[p, j, TORQUE_CMD] = arena[at(j + 1, TAU_CMD) + b]
                    torque_in[p, j, TORQUE_APPLIED] = arena[at(j + 1, TAU_APPLIED) + b]
            for j in range(nj):
                out_stop_time[p, j] = arena[at(j + 1, STOP_TIME) + b]
                out_angle_range[p, j, 0] = arena[at(j + 1, THETA_MIN) + b]
                out_angle_range[p, j, 1] = arena[at(j + 1, THETA_MAX) + b]
            for kk in range(failed_at[b], n_rec):
                if cpg and osc_records:
                    out_osc[p, kk] = np.nan
                out_base[p, kk, :] = np.nan
                out_base_vel[p, kk, :] = np.nan
                out_theta[p, kk, :] = np.nan
                out_thetad[p, kk, :] = np.nan
                out_points[p, kk] = np.nan


def _variant(tendons: bool, types: bool, cpg: bool):
    # The flags are the variant's closure constants: numba types them as literals in the
    # call below, so `rollout` and everything it calls compile once per triple, with the
    # branches of the features that are off pruned; the cache keeps each pair apart.
    @njit(cache=True, error_model=ERROR_MODEL)
    def rollout_variant(
        links,
        joints,
        muscles,
        time_lag,
        wave_in,
        torque_in,
        onsets,
        duty,
        table,
        gains,
        q0,
        v0,
        a0,
        iset,
        fset,
        out_base,
        out_base_vel,
        out_theta,
        out_thetad,
        out_points,
        out_stim,
        out_act,
        out_len,
        out_vel,
        out_force,
        out_torque,
        out_energy_rate,
        out_energy,
        out_stop_time,
        out_angle_range,
        out_ok,
        out_step_oscillation,
        cpg_pairs,
        cpg_nodes,
        cpg_edges,
        cpg_state,
        out_osc,
        stim_in,
    ):
        rollout(
            links,
            joints,
            muscles,
            time_lag,
            wave_in,
            torque_in,
            onsets,
            duty,
            table,
            gains,
            q0,
            v0,
            a0,
            iset,
            fset,
            out_base,
            out_base_vel,
            out_theta,
            out_thetad,
            out_points,
            out_stim,
            out_act,
            out_len,
            out_vel,
            out_force,
            out_torque,
            out_energy_rate,
            out_energy,
            out_stop_time,
            out_angle_range,
            out_ok,
            out_step_oscillation,
            cpg_pairs,
            cpg_nodes,
            cpg_edges,
            cpg_state,
            out_osc,
            stim_in,
            tendons,
            types,
            cpg,
        )

    return rollout_variant


_VARIANTS = {
    (tendons, types, cpg): _variant(tendons, types, cpg)
    for tendons in (False, True)
    for types in (False, True)
    for cpg in (False, True)
}


def specialised_rollout(tendons: bool, types: bool, cpg: bool = False):
    """The `rollout` compiled for muscle-tendon units (``tendons``), slow and fast fibres
    (``types``) and the CPG (``cpg``) on or off: same arguments as `rollout` but these
    three."""
    return _VARIANTS[bool(tendons), bool(types), bool(cpg)]
