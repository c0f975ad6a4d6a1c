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

from salamuscle.emg import half_sine_burst_kernel
from salamuscle.energy import metabolic_rate_kernel
from salamuscle.engine.dynamics import (
    BLOCK,
    LINK_LENGTH,
    W_COS,
    W_SIN,
    WORK_ROWS,
    accelerations,
    joint_rotations,
)
from salamuscle.muscle import (
    B_ACTIVATION,
    T_ACTIVATION,
    activation_step_euler_kernel,
    activation_step_exact_kernel,
    force_length_kernel,
    force_length_log_slope_kernel,
    force_velocity_kernel,
    force_velocity_slope_kernel,
    passive_force_kernel,
    passive_force_slope_kernel,
)
from salamuscle.vecmath import ERROR_MODEL, FASTMATH, sin_cos, sin_cos_any

MODE_MUSCLE, MODE_PRESCRIBED, MODE_PD = 0, 1, 2
STIM_BURSTS, STIM_TABLE = 0, 1
INTEGRATOR_EULER, INTEGRATOR_EXTRAPOLATED, INTEGRATOR_BDF2 = 0, 1, 2
MUSCLE_F_MAX, MUSCLE_L_OPT, MUSCLE_R = range(3)
JOINT_STIFFNESS, JOINT_DAMPING, JOINT_REST_LENGTH, JOINT_LIMIT, JOINT_LIMIT_STIFFNESS = range(5)
JOINT_LIMIT_DAMPING = 5
JOINT_COLUMNS = 6
# Integer and float settings travel in two small arrays (indices below) to keep the
# compiled signature short.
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
) = range(9)
I_COUNT = 9
F_DT, F_W, F_V_REL, F_AMPLITUDE, F_FREQUENCY, F_WAVE_FREQUENCY, F_SLOW_FRACTION = range(7)
F_COUNT = 7


# The helpers called inside loops over lanes are inlined (numba compiles every function on
# its own, so LLVM never inlines a call, and a loop with a call in it is not vectorised).
@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def _muscle(a, l, v, f_max, l_opt, w, v_rel):
    """Contractile force, passive force, dF/dl and dF/dv of one muscle."""
    v_max = v_rel * l_opt
    fl = force_length_kernel(l, l_opt, w)
    fv = force_velocity_kernel(v, v_max)
    f_ce = f_max * a * fl * fv
    f_pe = passive_force_kernel(l, f_max, l_opt, w)
    # f_l' = f_l (ln f_l)': one exponential per muscle and step.
    dfdl = f_ce * force_length_log_slope_kernel(l, l_opt, w) + passive_force_slope_kernel(
        l, f_max, l_opt, w
    )
    dfdv = f_max * a * fl * force_velocity_slope_kernel(v, v_max)
    return f_ce, f_pe, dfdl, dfdv


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _points(links, base, theta, heading, out):
    """World positions (n_links + 1, 2, BLOCK) of the snout tip, every joint and the tail
    tip, all lanes at once: the links' headings come from composing the joint rotations.
    ``heading`` (2, BLOCK) is scratch."""
    for b in range(BLOCK):
        s, c = sin_cos_any(base[2, b])
        heading[0, b] = c
        heading[1, b] = s
        out[0, 0, b] = base[0, b]
        out[0, 1, b] = base[1, b]
    for i in range(links.shape[0]):
        length = links[i, LINK_LENGTH]
        for b in range(BLOCK):
            c = heading[0, b]
            s = heading[1, b]
            if i > 0:  # heading_i = heading_{i-1} - theta_{i-1}
                st, ct = sin_cos(theta[i - 1, b])
                c, s = c * ct + s * st, s * ct - c * st
                heading[0, b] = c
                heading[1, b] = s
            out[i + 1, 0, b] = out[i, 0, b] - length * c
            out[i + 1, 1, b] = out[i, 1, b] - length * s


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def _wave(wave, two_pi_f, t, j, b):
    """Angle, rate and acceleration of joint j in lane b: A sin(2 pi f t - Phi)."""
    amp = wave[j, 0, b]
    s, c = sin_cos_any(two_pi_f * t - wave[j, 1, b])
    return amp * s, amp * two_pi_f * c, -amp * two_pi_f**2 * s


# Largest disagreement between the full step and the two half steps, as a fraction of
# 1 + |joint velocity in rad/s|, for which the extrapolated step is combined.
EXTRAPOLATION_TOLERANCE = 0.02
# Largest gap between a BDF2 step's result and its extrapolated state, in the same units,
# for which the next step is BDF2 again.
BDF2_TOLERANCE = 0.5
# Slots of the per-block state arrays. START holds y_n and PREV y_{n-1}; a stage writes
# NEW. Extrapolation: the full step lands in NEW, the half steps in MID then END.
# BDF2: MID holds the extrapolated state y*, END the history combination (q_hat, v_hat).
START, NEW, MID, END, PREV = range(5)
N_SLOTS = 5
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


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _bdf2_predict(base, vb, theta, thetad, smooth, weight, lane_beta, dt):
    """The evaluation state (slot MID) and the history combination (slot END) of every
    lane's next step, from START and PREV, and its beta (``lane_beta``, s)."""
    for b in range(BLOCK):
        weight[b] = 1.0 if smooth[b] else 0.0
        lane_beta[b] = dt - weight[b] * dt / 3.0
    for b in range(BLOCK):
        wb = weight[b]
        phi = base[START, 2, b]
        omega = vb[START, 0, b]
        sm, cm = sin_cos_any(phi + 0.5 * dt * omega)
        drift_x = dt * (cm * vb[START, 1, b] - sm * vb[START, 2, b])
        drift_y = dt * (sm * vb[START, 1, b] + cm * vb[START, 2, b])
        for r_ in range(3):
            x_n = base[START, r_, b]
            step = x_n - base[PREV, r_, b]
            base[END, r_, b] = x_n + wb * step / 3.0
            base[MID, r_, b] = x_n + wb * step
            x_n = vb[START, r_, b]
            step = x_n - vb[PREV, r_, b]
            vb[END, r_, b] = x_n + wb * step / 3.0
            vb[MID, r_, b] = x_n + wb * step
        base[MID, 0, b] += (1.0 - wb) * drift_x
        base[MID, 1, b] += (1.0 - wb) * drift_y
        base[MID, 2, b] += (1.0 - wb) * dt * omega
    for j in range(theta.shape[1]):
        for b in range(BLOCK):
            wb = weight[b]
            x_n = theta[START, j, b]
            v_n = thetad[START, j, b]
            step = x_n - theta[PREV, j, b]
            theta[END, j, b] = x_n + wb * step / 3.0
            theta[MID, j, b] = x_n + wb * step + (1.0 - wb) * dt * v_n
            step = v_n - thetad[PREV, j, b]
            thetad[END, j, b] = v_n + wb * step / 3.0
            thetad[MID, j, b] = v_n + wb * step


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _activate(
    act_from,
    act_to,
    stim,
    table,
    i_row,
    i_next,
    frac,
    onsets,
    duty,
    lag_b,
    t_stim,
    frequency,
    amplitude,
    stim_bursts,
    euler_activation,
    h_act,
):
    """Stimulation ``stim`` at ``t_stim`` (the reconstructed bursts, or the table
    interpolated between rows ``i_row`` and ``i_next``) and the activation after ``h_act``
    s (exact update, the stimulation held), from ``act_from`` into ``act_to``."""
    for j in range(act_from.shape[0]):
        for s in range(2):
            u_table = (1.0 - frac) * table[i_row, j, s] + frac * table[i_next, j, s]
            onset = onsets[j, s]
            duty_j = duty[j]
            for b in range(BLOCK):
                u_burst = half_sine_burst_kernel(
                    t_stim - lag_b[b], frequency, onset, duty_j, amplitude
                )
                u = u_burst if stim_bursts else u_table
                stim[j, s, b] = u
                a = act_from[j, s, b]
                a_euler = activation_step_euler_kernel(a, u, h_act, B_ACTIVATION, T_ACTIVATION)
                a_exact = activation_step_exact_kernel(a, u, h_act, B_ACTIVATION, T_ACTIVATION)
                act_to[j, s, b] = a_euler if euler_activation else a_exact


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _joint_torques(
    mode,
    joints,
    gains,
    na,
    th,
    thd,
    act,
    work,
    arm_r,
    f_max,
    l_opt,
    w,
    v_rel,
    wave_b,
    two_pi_f,
    t,
    use_fd,
    beta,
    l_prev,
    lengths,
    vel,
    force,
    f_active,
    act_used,
    tau_phys,
    stiff,
    damp,
):
    """Joint torques ``tau_phys`` (N*m) at the joint state (th, thd), whose
    `joint_rotations` ``work`` holds, with the activation ``act`` (na, 2, BLOCK); and the
    damping ``damp`` and stiffness ``stiff`` treated implicitly: springs, dampers, stops,
    and the muscles (their lengths, velocities and forces are kept) or the PD controller."""
    for j in range(th.shape[0]):
        k_spring = joints[j, JOINT_STIFFNESS]
        b_joint = joints[j, JOINT_DAMPING]
        limit = joints[j, JOINT_LIMIT]
        k_stop = joints[j, JOINT_LIMIT_STIFFNESS]
        b_stop = joints[j, JOINT_LIMIT_DAMPING]
        for b in range(BLOCK):
            # Mechanical stop: a stiff spring and damper beyond the joint's range.
            excess = abs(th[j, b]) - limit
            beyond = excess > 0.0
            stop = math.copysign(k_stop * excess, th[j, b]) + b_stop * thd[j, b]
            tau_phys[j, b] = -k_spring * th[j, b] - b_joint * thd[j, b] - (stop if beyond else 0.0)
            stiff[j, b] = k_spring + (k_stop if beyond else 0.0)
            damp[j, b] = b_joint + (b_stop if beyond else 0.0)
        if j < na and mode == MODE_MUSCLE:
            d = joints[j, JOINT_REST_LENGTH]
            for b in range(BLOCK):
                r = arm_r[j, b]
                tan_h = -work[j + 1, W_SIN, b] / (1.0 + work[j + 1, W_COS, b])
                sec2 = 1.0 + tan_h * tan_h
                l_left = d - r * tan_h
                l_right = d + r * tan_h
                lengths[j, 0, b] = l_left
                lengths[j, 1, b] = l_right
                v_analytic = 0.5 * r * sec2 * thd[j, b]
                v_left = (l_prev[j, 0, b] - l_left) / beta[b] if use_fd else v_analytic
                v_right = (l_prev[j, 1, b] - l_right) / beta[b] if use_fd else -v_analytic
                vel[j, 0, b] = v_left
                vel[j, 1, b] = v_right
                l_prev[j, 0, b] = l_left
                l_prev[j, 1, b] = l_right
                a_left = act[j, 0, b]
                a_right = act[j, 1, b]
                act_used[j, 0, b] = a_left
                act_used[j, 1, b] = a_right
                fl_ce, fl_pe, dl_dl, dl_dv = _muscle(
                    a_left, l_left, v_left, f_max[j, b], l_opt[j, b], w, v_rel
                )
                fr_ce, fr_pe, dr_dl, dr_dv = _muscle(
                    a_right, l_right, v_right, f_max[j, b], l_opt[j, b], w, v_rel
                )
                f_active[j, 0, b] = fl_ce
                f_active[j, 1, b] = fr_ce
                force[j, 0, b] = fl_ce + fl_pe
                force[j, 1, b] = fr_ce + fr_pe
                arm2 = 0.25 * r * r * sec2
                tau_phys[j, b] += 0.5 * r * (fl_ce + fl_pe - fr_ce - fr_pe)
                # Only a positive stiffness is treated implicitly (max() is a call).
                k_muscle = arm2 * (dl_dl + dr_dl)
                stiff[j, b] += k_muscle if k_muscle > 0.0 else 0.0
                damp[j, b] -= arm2 * (dl_dv + dr_dv)
        elif j < na and mode == MODE_PD:
            for b in range(BLOCK):
                target, target_rate, _ = _wave(wave_b, two_pi_f, t, j, b)
                tau_phys[j, b] += gains[j, 0] * (target - th[j, b]) + gains[j, 1] * (
                    target_rate - thd[j, b]
                )
                stiff[j, b] += gains[j, 0]
                damp[j, b] += gains[j, 1]


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _energy_rates(
    model,
    stim,
    act,
    lengths,
    vel,
    f_active,
    force,
    f_max,
    l_opt,
    w,
    v_rel,
    slow_fraction,
    clamp,
    energy_h,
    erate,
    energy,
):
    """Metabolic rate ``erate`` (W) of every muscle; ``energy`` += rate * ``energy_h``."""
    for j in range(act.shape[0]):
        for s in range(2):
            for b in range(BLOCK):
                rates = metabolic_rate_kernel(
                    model,
                    stim[j, s, b],
                    act[j, s, b],
                    lengths[j, s, b],
                    vel[j, s, b],
                    f_active[j, s, b],
                    force[j, s, b],
                    f_max[j, b],
                    l_opt[j, b],
                    w,
                    v_rel,
                    slow_fraction,
                    clamp,
                )
                erate[j, s, b] = rates[3]
                energy[j, s, b] += rates[3] * energy_h


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _record(
    p0,
    n_particles,
    rec,
    links,
    base,
    vb,
    theta,
    thetad,
    tau_phys,
    act_used,
    lengths,
    vel,
    force,
    erate,
    heading,
    points,
    out_base,
    out_base_vel,
    out_theta,
    out_thetad,
    out_points,
    out_act,
    out_len,
    out_vel,
    out_force,
    out_torque,
    out_energy_rate,
):
    """Write the state (base, vb, theta, thetad: one slot) and the forces of record ``rec``
    for the block's particles p0 .. p0 + BLOCK - 1 that exist."""
    nj = theta.shape[0]
    _points(links, base, theta, heading, points)
    for b in range(BLOCK):
        p = p0 + b
        if p >= n_particles:
            continue
        for i in range(points.shape[0]):
            out_points[p, rec, i, 0] = points[i, 0, b]
            out_points[p, rec, i, 1] = points[i, 1, b]
        s0, c0 = sin_cos_any(base[2, b])
        out_base_vel[p, rec, 0] = c0 * vb[1, b] - s0 * vb[2, b]
        out_base_vel[p, rec, 1] = s0 * vb[1, b] + c0 * vb[2, b]
        out_base_vel[p, rec, 2] = vb[0, b]
        for r_ in range(3):
            out_base[p, rec, r_] = base[r_, b]
        for j in range(nj):
            out_theta[p, rec, j] = theta[j, b]
            out_thetad[p, rec, j] = thetad[j, b]
            out_torque[p, rec, j] = tau_phys[j, b]
        if out_act.shape[1] > 0:
            for j in range(act_used.shape[0]):
                for s in range(2):
                    out_act[p, rec, j, s] = act_used[j, s, b]
                    out_len[p, rec, j, s] = lengths[j, s, b]
                    out_vel[p, rec, j, s] = vel[j, s, b]
                    out_force[p, rec, j, s] = force[j, s, b]
                    out_energy_rate[p, rec, j, s] = erate[j, s, b]


@njit(cache=True, parallel=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def rollout(
    links,
    joints,
    quad_s,
    quad_w,
    muscles,
    time_lag,
    wave,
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
    out_act,
    out_len,
    out_vel,
    out_force,
    out_torque,
    out_energy_rate,
    out_energy,
    out_ok,
):
    """Simulate ``P = muscles.shape[0]`` particles for ``iset[I_N_STEPS]`` steps, `BLOCK`
    particles at a time in SIMD lanes, blocks in parallel.

    Records every ``iset[I_RECORD_EVERY]`` steps (and the last state) into the ``out_*``
    arrays; ``out_act`` .. ``out_energy_rate`` may have zero time length to skip muscle
    recording. ``out_ok[p]`` is False when particle p's state stopped being finite (its
    later records are NaN).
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
    stim_bursts = iset[I_STIM] == STIM_BURSTS
    euler_activation = iset[I_EULER_ACTIVATION] != 0
    velocity_fd = iset[I_VELOCITY_FD] != 0
    energy_model = iset[I_ENERGY_MODEL]
    clamp = iset[I_CLAMP] != 0
    w = fset[F_W]
    v_rel = fset[F_V_REL]
    frequency = fset[F_FREQUENCY]
    amplitude = fset[F_AMPLITUDE]
    two_pi_f = 2.0 * math.pi * fset[F_WAVE_FREQUENCY]
    n_rec = out_base.shape[1]
    n_table = table.shape[0]
    if integrator == INTEGRATOR_EXTRAPOLATED:
        stages_first = STAGES_EXTRAPOLATED
        stages_next = STAGES_EXTRAPOLATED
    elif integrator == INTEGRATOR_BDF2:
        stages_first = STAGES_BDF2_FIRST
        stages_next = STAGES_BDF2
    else:
        stages_first = STAGES_EULER
        stages_next = STAGES_EULER
    n_blocks = (n_particles + BLOCK - 1) // BLOCK
    for blk in prange(n_blocks):
        # Lanes past the last particle repeat it and are not written out.
        lane_p = np.empty(BLOCK, dtype=np.int64)
        for b in range(BLOCK):
            lane_p[b] = min(blk * BLOCK + b, n_particles - 1)
        base = np.empty((N_SLOTS, 3, BLOCK))
        vb = np.empty((N_SLOTS, 3, BLOCK))
        theta = np.empty((N_SLOTS, nj, BLOCK))
        thetad = np.empty((N_SLOTS, nj, BLOCK))
        act = np.empty((N_SLOTS, na, 2, BLOCK))
        f_max = np.empty((na, BLOCK))
        l_opt = np.empty((na, BLOCK))
        arm_r = np.empty((na, BLOCK))
        wave_b = np.empty((na, 2, BLOCK))
        lag_b = np.empty(BLOCK)
        for b in range(BLOCK):
            p = lane_p[b]
            phi = q0[p, 2]
            for r_ in range(3):
                base[START, r_, b] = q0[p, r_]
            vb[START, 0, b] = v0[p, 2]
            vb[START, 1, b] = math.cos(phi) * v0[p, 0] + math.sin(phi) * v0[p, 1]
            vb[START, 2, b] = -math.sin(phi) * v0[p, 0] + math.cos(phi) * v0[p, 1]
            for j in range(nj):
                theta[START, j, b] = q0[p, 3 + j]
                thetad[START, j, b] = v0[p, 3 + j]
            for j in range(na):
                f_max[j, b] = muscles[p, j, MUSCLE_F_MAX]
                l_opt[j, b] = muscles[p, j, MUSCLE_L_OPT]
                arm_r[j, b] = muscles[p, j, MUSCLE_R]
                wave_b[j, 0, b] = wave[p, j, 0]
                wave_b[j, 1, b] = wave[p, j, 1]
                for s in range(2):
                    act[START, j, s, b] = a0[p, j, s]
            lag_b[b] = time_lag[p]
            # A restart blends in the previous state with weight zero: it must be finite.
            for r_ in range(3):
                base[PREV, r_, b] = base[START, r_, b]
                vb[PREV, r_, b] = vb[START, r_, b]
            for j in range(nj):
                theta[PREV, j, b] = theta[START, j, b]
                thetad[PREV, j, b] = thetad[START, j, b]
        stim = np.zeros((na, 2, BLOCK))
        act_used = np.zeros((na, 2, BLOCK))
        lengths = np.zeros((na, 2, BLOCK))
        l_prev = np.empty((na, 2, BLOCK))
        vel = np.zeros((na, 2, BLOCK))
        force = np.zeros((na, 2, BLOCK))
        f_active = np.zeros((na, 2, BLOCK))
        erate = np.zeros((na, 2, BLOCK))
        energy = np.zeros((na, 2, BLOCK))
        tau = np.zeros((nj, BLOCK))
        tau_phys = np.zeros((nj, BLOCK))
        armature = np.zeros((nj, BLOCK))
        stiff = np.zeros((nj, BLOCK))
        damp = np.zeros((nj, BLOCK))
        prescribed = np.zeros(nj, dtype=np.bool_)
        if mode == MODE_PRESCRIBED:
            prescribed[:na] = True
        qdd_presc = np.zeros((nj, BLOCK))
        work = np.zeros((n_links, WORK_ROWS, BLOCK))
        base_acc = np.empty((3, BLOCK))
        thetadd = np.empty((nj, BLOCK))
        tau_out = np.empty((nj, BLOCK))
        points = np.empty((n_links + 1, 2, BLOCK))
        heading = np.empty((2, BLOCK))
        ok = np.ones(BLOCK, dtype=np.bool_)
        beta = np.empty(BLOCK)
        lane_beta = np.empty(BLOCK)
        weight = np.empty(BLOCK)
        smooth = np.zeros(BLOCK, dtype=np.bool_)
        failed_at = np.full(BLOCK, n_rec, dtype=np.int64)
        for j in range(na):
            for b in range(BLOCK):
                tan_h = math.tan(0.5 * theta[START, j, b])
                l_prev[j, 0, b] = joints[j, JOINT_REST_LENGTH] - arm_r[j, b] * tan_h
                l_prev[j, 1, b] = joints[j, JOINT_REST_LENGTH] + arm_r[j, b] * tan_h
        rec = 0
        for k in range(n_steps + 1):
            stages = stages_first if k == 0 else stages_next
            if integrator == INTEGRATOR_BDF2 and k > 0:
                # The step's forces were evaluated at a prediction of y_k: the recorded ones
                # are those of y_k itself (the prescribed torque stays the predicted one's).
                if k % record_every == 0 or k == n_steps:
                    joint_rotations(theta[START], work)
                    _joint_torques(
                        mode,
                        joints,
                        gains,
                        na,
                        theta[START],
                        thetad[START],
                        act[START],
                        work,
                        arm_r,
                        f_max,
                        l_opt,
                        w,
                        v_rel,
                        wave_b,
                        two_pi_f,
                        k * dt,
                        False,
                        beta,
                        l_prev,
                        lengths,
                        vel,
                        force,
                        f_active,
                        act_used,
                        tau_phys,
                        stiff,
                        damp,
                    )
                    if mode == MODE_PRESCRIBED:
                        for j in range(na):
                            for b in range(BLOCK):
                                tau_phys[j, b] = tau_out[j, b]
                    if mode == MODE_MUSCLE and energy_model >= 0:
                        _energy_rates(
                            energy_model,
                            stim,
                            act_used,
                            lengths,
                            vel,
                            f_active,
                            force,
                            f_max,
                            l_opt,
                            w,
                            v_rel,
                            fset[F_SLOW_FRACTION],
                            clamp,
                            0.0,
                            erate,
                            energy,
                        )
                    _record(
                        blk * BLOCK,
                        n_particles,
                        rec,
                        links,
                        base[START],
                        vb[START],
                        theta[START],
                        thetad[START],
                        tau_phys,
                        act_used,
                        lengths,
                        vel,
                        force,
                        erate,
                        heading,
                        points,
                        out_base,
                        out_base_vel,
                        out_theta,
                        out_thetad,
                        out_points,
                        out_act,
                        out_len,
                        out_vel,
                        out_force,
                        out_torque,
                        out_energy_rate,
                    )
                    rec += 1
                if k == n_steps:
                    break
            if integrator == INTEGRATOR_BDF2:
                # Per lane: BDF2 where the last step was smooth (weight 1), else one
                # linearly implicit backward Euler step about the constant-velocity
                # prediction (weight 0, a restart). Written as blends so the lanes vectorise.
                _bdf2_predict(base, vb, theta, thetad, smooth, weight, lane_beta, dt)
            for stage in range(stages.shape[0]):
                ev = int(stages[stage, S_EVAL])
                hat = int(stages[stage, S_HAT])
                dst = int(stages[stage, S_DST])
                src_act = int(stages[stage, S_ACT])
                lane_beta_stage = stages[stage, S_LANE_BETA] != 0.0
                for b in range(BLOCK):
                    beta[b] = lane_beta[b] if lane_beta_stage else stages[stage, S_BETA] * dt
                t = (k + stages[stage, S_T_EVAL]) * dt
                t_stim = (k + stages[stage, S_T_STIM]) * dt
                t_new = (k + stages[stage, S_T_NEW]) * dt
                h_act = stages[stage, S_H_ACT] * dt
                turn_fraction = stages[stage, S_HEADING]
                use_fd = velocity_fd and k > 0
                energy_h = stages[stage, S_ENERGY] * dt
                th = theta[ev]
                thd = thetad[ev]
                if mode == MODE_PRESCRIBED:
                    for j in range(na):
                        for b in range(BLOCK):
                            th[j, b], thd[j, b], qdd_presc[j, b] = _wave(wave_b, two_pi_f, t, j, b)
                joint_rotations(th, work)
                # Stimulation and activation (exact update, the stimulation held over the
                # activation's step). A table is interpolated linearly between its samples.
                row = k + stages[stage, S_T_STIM]
                i_row = min(int(row), n_table - 1)
                i_next = min(i_row + 1, n_table - 1)
                frac = row - int(row)
                if mode == MODE_MUSCLE:
                    _activate(
                        act[src_act],
                        act[dst],
                        stim,
                        table,
                        i_row,
                        i_next,
                        frac,
                        onsets,
                        duty,
                        lag_b,
                        t_stim,
                        frequency,
                        amplitude,
                        stim_bursts,
                        euler_activation,
                        h_act,
                    )
                else:
                    for j in range(na):
                        for s in range(2):
                            for b in range(BLOCK):
                                act[dst, j, s, b] = act[src_act, j, s, b]
                _joint_torques(
                    mode,
                    joints,
                    gains,
                    na,
                    th,
                    thd,
                    act[dst],
                    work,
                    arm_r,
                    f_max,
                    l_opt,
                    w,
                    v_rel,
                    wave_b,
                    two_pi_f,
                    t,
                    use_fd,
                    beta,
                    l_prev,
                    lengths,
                    vel,
                    force,
                    f_active,
                    act_used,
                    tau_phys,
                    stiff,
                    damp,
                )
                # The joint torque at the new state, linearised about the evaluated one.
                for j in range(nj):
                    for b in range(BLOCK):
                        predicted = theta[hat, j, b] + beta[b] * thetad[hat, j, b] - th[j, b]
                        tau[j, b] = (
                            tau_phys[j, b]
                            - stiff[j, b] * predicted
                            - damp[j, b] * (thetad[hat, j, b] - thd[j, b])
                        )
                        armature[j, b] = beta[b] * damp[j, b] + beta[b] * beta[b] * stiff[j, b]
                needs_rates = energy_h > 0.0 or stages[stage, S_RECORD] != 0.0
                if mode == MODE_MUSCLE and energy_model >= 0 and needs_rates:
                    _energy_rates(
                        energy_model,
                        stim,
                        act_used,
                        lengths,
                        vel,
                        f_active,
                        force,
                        f_max,
                        l_opt,
                        w,
                        v_rel,
                        fset[F_SLOW_FRACTION],
                        clamp,
                        energy_h,
                        erate,
                        energy,
                    )
                accelerations(
                    links,
                    quad_s,
                    quad_w,
                    vb[ev],
                    thd,
                    tau,
                    armature,
                    prescribed,
                    qdd_presc,
                    work,
                    base_acc,
                    thetadd,
                    tau_out,
                )
                if mode == MODE_PRESCRIBED:
                    for j in range(na):
                        for b in range(BLOCK):
                            tau_phys[j, b] = tau_out[j, b]
                if stages[stage, S_RECORD] != 0.0:
                    if k % record_every == 0 or k == n_steps:
                        _record(
                            blk * BLOCK,
                            n_particles,
                            rec,
                            links,
                            base[START],
                            vb[START],
                            theta[START],
                            thetad[START],
                            tau_phys,
                            act_used,
                            lengths,
                            vel,
                            force,
                            erate,
                            heading,
                            points,
                            out_base,
                            out_base_vel,
                            out_theta,
                            out_thetad,
                            out_points,
                            out_act,
                            out_len,
                            out_vel,
                            out_force,
                            out_torque,
                            out_energy_rate,
                        )
                        rec += 1
                    if k == n_steps:
                        break
                # Velocities first, then positions with the new velocities.
                for b in range(BLOCK):
                    for r_ in range(3):
                        vb[dst, r_, b] = vb[hat, r_, b] + beta[b] * base_acc[r_, b]
                    sm, cm = sin_cos_any(base[hat, 2, b] + turn_fraction * beta[b] * vb[dst, 0, b])
                    base[dst, 0, b] = base[hat, 0, b] + beta[b] * (
                        cm * vb[dst, 1, b] - sm * vb[dst, 2, b]
                    )
                    base[dst, 1, b] = base[hat, 1, b] + beta[b] * (
                        sm * vb[dst, 1, b] + cm * vb[dst, 2, b]
                    )
                    base[dst, 2, b] = base[hat, 2, b] + beta[b] * vb[dst, 0, b]
                for j in range(nj):
                    if prescribed[j]:
                        for b in range(BLOCK):
                            theta[dst, j, b], thetad[dst, j, b], _ = _wave(
                                wave_b, two_pi_f, t_new, j, b
                            )
                    else:
                        for b in range(BLOCK):
                            thetad[dst, j, b] = thetad[hat, j, b] + beta[b] * thetadd[j, b]
                            theta[dst, j, b] = theta[hat, j, b] + beta[b] * thetad[dst, j, b]
            if k == n_steps:
                break
            final = END if integrator == INTEGRATOR_EXTRAPOLATED else NEW
            for b in range(BLOCK):
                if integrator == INTEGRATOR_BDF2:
                    # A BDF2 step is smooth when it lands near its extrapolated state; after
                    # one that is not (a muscle crossing the kink of its force-velocity curve,
                    # a stop engaging), the history would carry the jump on: restart.
                    was_bdf2 = smooth[b] and k > 0
                    smooth[b] = True
                    if was_bdf2:
                        for j in range(nj):
                            gap = abs(thetad[NEW, j, b] - thetad[MID, j, b])
                            if gap > BDF2_TOLERANCE * (1.0 + abs(thetad[NEW, j, b])):
                                smooth[b] = False
                    for r_ in range(3):
                        base[PREV, r_, b] = base[START, r_, b]
                        vb[PREV, r_, b] = vb[START, r_, b]
                    for j in range(nj):
                        theta[PREV, j, b] = theta[START, j, b]
                        thetad[PREV, j, b] = thetad[START, j, b]
                combine = integrator == INTEGRATOR_EXTRAPOLATED
                if combine:
                    # Where the two solutions disagree by far more than a smooth step allows
                    # (a muscle crossing the kink of its force-velocity curve, a stop
                    # engaging), extrapolating would amplify the disagreement: keep the two
                    # half steps.
                    for j in range(nj):
                        gap = abs(thetad[END, j, b] - thetad[NEW, j, b])
                        if gap > EXTRAPOLATION_TOLERANCE * (1.0 + abs(thetad[END, j, b])):
                            combine = False
                if combine:
                    for r_ in range(3):
                        base[START, r_, b] = 2.0 * base[END, r_, b] - base[NEW, r_, b]
                        vb[START, r_, b] = 2.0 * vb[END, r_, b] - vb[NEW, r_, b]
                    for j in range(nj):
                        theta[START, j, b] = 2.0 * theta[END, j, b] - theta[NEW, j, b]
                        thetad[START, j, b] = 2.0 * thetad[END, j, b] - thetad[NEW, j, b]
                else:
                    for r_ in range(3):
                        base[START, r_, b] = base[final, r_, b]
                        vb[START, r_, b] = vb[final, r_, b]
                    for j in range(nj):
                        theta[START, j, b] = theta[final, j, b]
                        thetad[START, j, b] = thetad[final, j, b]
                for j in range(na):
                    for s in range(2):
                        act[START, j, s, b] = act[final, j, s, b]
                if ok[b]:
                    finite = math.isfinite(base[START, 0, b]) and math.isfinite(base[START, 1, b])
                    for j in range(nj):
                        if not (
                            math.isfinite(theta[START, j, b]) and abs(theta[START, j, b]) < math.pi
                        ):
                            finite = False
                    if not finite:
                        ok[b] = False
                        failed_at[b] = rec
                        # Restart the lane from rest so its numbers stay harmless; its
                        # records from here on are overwritten with NaN below.
                        for slot in (START, PREV):
                            for r_ in range(3):
                                base[slot, r_, b] = 0.0
                                vb[slot, r_, b] = 0.0
                            for j in range(nj):
                                theta[slot, j, b] = 0.0
                                thetad[slot, j, b] = 0.0
        for b in range(BLOCK):
            p = blk * BLOCK + b
            if p >= n_particles:
                continue
            out_ok[p] = ok[b]
            for j in range(na):
                for s in range(2):
                    out_energy[p, j, s] = energy[j, s, b]
            for kk in range(failed_at[b], n_rec):
                out_base[p, kk, :] = np.nan
                out_base_vel[p, kk, :] = np.nan
                out_theta[p, kk, :] = np.nan
                out_thetad[p, kk, :] = np.nan
                out_points[p, kk] = np.nan
