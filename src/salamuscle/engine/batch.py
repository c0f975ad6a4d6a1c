"""The batched rollout: P parameter sets, the whole simulation inside one compiled call.

Each step, for each particle (in parallel over particles): stimulation, then activation
(exact update), then muscle forces from the current joint state, then joint torques
(muscles, or the PD controller, or the prescribed motion), passive joint springs, dampers
and mechanical stops, water, and the articulated-body solve of one linearly implicit Euler
step, whose implicit part is the joint-local damping and stiffness of muscles, PD gains,
springs and stops.

``INTEGRATOR_EULER`` takes that step as it is (first order). ``INTEGRATOR_EXTRAPOLATED``
(the default) takes one step of h and two of h/2 and combines them as 2 y_{h/2} - y_h:
Richardson extrapolation of the linearly implicit Euler, second order and still L-stable
(its stability function 2/(1 - z/2)^2 - 1/(1 - z) vanishes as z -> -infinity), so stiff
muscle modes are damped, not left ringing as a sawtooth.
"""

import math

import numpy as np
from numba import njit, prange

from salamuscle.emg import half_sine_burst_kernel
from salamuscle.energy import metabolic_rate_kernel
from salamuscle.engine.dynamics import (
    BLOCK,
    ERROR_MODEL,
    FASTMATH,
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

MODE_MUSCLE, MODE_PRESCRIBED, MODE_PD = 0, 1, 2
STIM_BURSTS, STIM_TABLE = 0, 1
INTEGRATOR_EULER, INTEGRATOR_EXTRAPOLATED = 0, 1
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


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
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
def _points(links, base, theta, b, out):
    """World positions of the snout tip, every joint and the tail tip of lane b."""
    x, y, phi = base[0, b], base[1, b], base[2, b]
    out[0, 0] = x
    out[0, 1] = y
    for i in range(links.shape[0]):
        if i > 0:
            phi -= theta[i - 1, b]
        x -= links[i, LINK_LENGTH] * math.cos(phi)
        y -= links[i, LINK_LENGTH] * math.sin(phi)
        out[i + 1, 0] = x
        out[i + 1, 1] = y


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _wave(wave, two_pi_f, t, j, b):
    """Angle, rate and acceleration of joint j in lane b: A sin(2 pi f t - Phi)."""
    amp = wave[j, 0, b]
    arg = two_pi_f * t - wave[j, 1, b]
    return amp * math.sin(arg), amp * two_pi_f * math.cos(arg), -amp * two_pi_f**2 * math.sin(arg)


# Largest disagreement between the full step and the two half steps, as a fraction of
# 1 + |joint velocity in rad/s|, for which the step is extrapolated.
EXTRAPOLATION_TOLERANCE = 0.02
# Slots of the per-block state arrays: the state at the step's start, after the full step,
# after the first and after the second half step.
START, FULL, HALF1, HALF2 = 0, 1, 2, 3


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
    extrapolate = iset[I_INTEGRATOR] == INTEGRATOR_EXTRAPOLATED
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
    record_muscles = out_act.shape[1] > 0
    n_rec = out_base.shape[1]
    # Stages (source slot, target slot, step fraction, time offset as a fraction of dt).
    if extrapolate:
        stages = np.array(
            [[START, HALF1, 0.5, 0.0], [HALF1, HALF2, 0.5, 0.5], [START, FULL, 1.0, 0.0]]
        )
    else:
        stages = np.array([[START, HALF1, 1.0, 0.0]])
    n_blocks = (n_particles + BLOCK - 1) // BLOCK
    for blk in prange(n_blocks):
        # Lanes past the last particle repeat it and are not written out.
        lane_p = np.empty(BLOCK, dtype=np.int64)
        for b in range(BLOCK):
            lane_p[b] = min(blk * BLOCK + b, n_particles - 1)
        base = np.empty((4, 3, BLOCK))
        vb = np.empty((4, 3, BLOCK))
        theta = np.empty((4, nj, BLOCK))
        thetad = np.empty((4, nj, BLOCK))
        act = np.empty((4, na, 2, BLOCK))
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
        stim = np.zeros((na, 2, BLOCK))
        lengths = np.zeros((na, 2, BLOCK))
        l_prev = np.empty((na, 2, BLOCK))
        vel = np.zeros((na, 2, BLOCK))
        force = np.zeros((na, 2, BLOCK))
        erate = np.zeros((na, 2, BLOCK))
        energy = np.zeros((na, 2, BLOCK))
        dfdl_sum = np.zeros(BLOCK)
        dfdv_sum = np.zeros(BLOCK)
        tau = np.zeros((nj, BLOCK))
        tau_phys = np.zeros((nj, BLOCK))
        armature = np.zeros((nj, BLOCK))
        stiff = np.zeros(BLOCK)
        damp = np.zeros(BLOCK)
        prescribed = np.zeros(nj, dtype=np.bool_)
        if mode == MODE_PRESCRIBED:
            prescribed[:na] = True
        qdd_presc = np.zeros((nj, BLOCK))
        work = np.zeros((n_links, WORK_ROWS, BLOCK))
        base_acc = np.empty((3, BLOCK))
        thetadd = np.empty((nj, BLOCK))
        tau_out = np.empty((nj, BLOCK))
        points = np.empty((n_links + 1, 2))
        ok = np.ones(BLOCK, dtype=np.bool_)
        failed_at = np.full(BLOCK, n_rec, dtype=np.int64)
        for j in range(na):
            for b in range(BLOCK):
                tan_h = math.tan(0.5 * theta[START, j, b])
                l_prev[j, 0, b] = joints[j, JOINT_REST_LENGTH] - arm_r[j, b] * tan_h
                l_prev[j, 1, b] = joints[j, JOINT_REST_LENGTH] + arm_r[j, b] * tan_h
        rec = 0
        for k in range(n_steps + 1):
            for stage in range(stages.shape[0]):
                src = int(stages[stage, 0])
                dst = int(stages[stage, 1])
                h = stages[stage, 2] * dt
                t = (k + stages[stage, 3]) * dt
                th = theta[src]
                thd = thetad[src]
                if mode == MODE_PRESCRIBED:
                    for j in range(na):
                        for b in range(BLOCK):
                            th[j, b], thd[j, b], qdd_presc[j, b] = _wave(wave_b, two_pi_f, t, j, b)
                joint_rotations(th, work)
                # Stimulation and activation. With no stimulation the exact update is a
                # plain decay: one exponential for all muscles.
                decay_unstimulated = math.exp(-B_ACTIVATION * h / T_ACTIVATION)
                for j in range(na):
                    for s in range(2):
                        for b in range(BLOCK):
                            a = act[src, j, s, b]
                            if mode == MODE_MUSCLE:
                                if stim_bursts:
                                    u = half_sine_burst_kernel(
                                        t - lag_b[b], frequency, onsets[j, s], duty[j], amplitude
                                    )
                                else:
                                    u = table[min(k, table.shape[0] - 1), j, s]
                                stim[j, s, b] = u
                                if euler_activation:
                                    a = activation_step_euler_kernel(
                                        a, u, h, B_ACTIVATION, T_ACTIVATION
                                    )
                                elif u == 0.0:
                                    a *= decay_unstimulated
                                else:
                                    a = activation_step_exact_kernel(
                                        a, u, h, B_ACTIVATION, T_ACTIVATION
                                    )
                            act[dst, j, s, b] = a
                # Joint torques, and the damping d and stiffness k treated implicitly.
                for j in range(nj):
                    k_spring = joints[j, JOINT_STIFFNESS]
                    b_joint = joints[j, JOINT_DAMPING]
                    limit = joints[j, JOINT_LIMIT]
                    k_stop = joints[j, JOINT_LIMIT_STIFFNESS]
                    b_stop = joints[j, JOINT_LIMIT_DAMPING]
                    for b in range(BLOCK):
                        tq = -k_spring * th[j, b] - b_joint * thd[j, b]
                        stiff[b] = k_spring
                        damp[b] = b_joint
                        # Mechanical stop: a stiff spring and damper beyond the joint's range.
                        excess = abs(th[j, b]) - limit
                        if excess > 0.0:
                            tq -= math.copysign(k_stop * excess, th[j, b]) + b_stop * thd[j, b]
                            stiff[b] += k_stop
                            damp[b] += b_stop
                        tau_phys[j, b] = tq
                    if j < na and mode == MODE_MUSCLE:
                        d = joints[j, JOINT_REST_LENGTH]
                        for b in range(BLOCK):
                            r = arm_r[j, b]
                            tan_h = -work[j + 1, W_SIN, b] / (1.0 + work[j + 1, W_COS, b])
                            sec2 = 1.0 + tan_h * tan_h
                            lengths[j, 0, b] = d - r * tan_h
                            lengths[j, 1, b] = d + r * tan_h
                            if velocity_fd and k > 0:
                                vel[j, 0, b] = (l_prev[j, 0, b] - lengths[j, 0, b]) / h
                                vel[j, 1, b] = (l_prev[j, 1, b] - lengths[j, 1, b]) / h
                            else:
                                vel[j, 0, b] = 0.5 * r * sec2 * thd[j, b]
                                vel[j, 1, b] = -vel[j, 0, b]
                            dfdl_sum[b] = 0.0
                            dfdv_sum[b] = 0.0
                            for s in range(2):
                                f_ce, f_pe, dfdl, dfdv = _muscle(
                                    act[dst, j, s, b],
                                    lengths[j, s, b],
                                    vel[j, s, b],
                                    f_max[j, b],
                                    l_opt[j, b],
                                    w,
                                    v_rel,
                                )
                                force[j, s, b] = f_ce + f_pe
                                dfdl_sum[b] += dfdl
                                dfdv_sum[b] += dfdv
                                if energy_model >= 0 and dst != FULL:
                                    rates = metabolic_rate_kernel(
                                        energy_model,
                                        stim[j, s, b],
                                        act[dst, j, s, b],
                                        lengths[j, s, b],
                                        vel[j, s, b],
                                        f_ce,
                                        f_ce + f_pe,
                                        f_max[j, b],
                                        l_opt[j, b],
                                        w,
                                        v_rel,
                                        fset[F_SLOW_FRACTION],
                                        clamp,
                                    )
                                    if dst == HALF1:
                                        erate[j, s, b] = rates[3]
                                    energy[j, s, b] += rates[3] * h
                                l_prev[j, s, b] = lengths[j, s, b]
                            arm2 = 0.25 * r * r * sec2
                            tau_phys[j, b] += 0.5 * r * (force[j, 0, b] - force[j, 1, b])
                            stiff[b] += max(0.0, arm2 * dfdl_sum[b])
                            damp[b] -= arm2 * dfdv_sum[b]
                    elif j < na and mode == MODE_PD:
                        for b in range(BLOCK):
                            target, target_rate, _ = _wave(wave_b, two_pi_f, t, j, b)
                            tau_phys[j, b] += gains[j, 0] * (target - th[j, b]) + gains[j, 1] * (
                                target_rate - thd[j, b]
                            )
                            stiff[b] += gains[j, 0]
                            damp[b] += gains[j, 1]
                    for b in range(BLOCK):
                        tau[j, b] = tau_phys[j, b] - h * stiff[b] * thd[j, b]
                        armature[j, b] = h * damp[b] + h * h * stiff[b]
                accelerations(
                    links,
                    quad_s,
                    quad_w,
                    vb[src],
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
                if dst == HALF1:
                    if mode == MODE_PRESCRIBED:
                        for j in range(na):
                            for b in range(BLOCK):
                                tau_phys[j, b] = tau_out[j, b]
                    if k % record_every == 0 or k == n_steps:
                        for b in range(BLOCK):
                            p = blk * BLOCK + b
                            if p >= n_particles:
                                continue
                            _points(links, base[START], theta[START], b, points)
                            out_points[p, rec] = points
                            c0 = math.cos(base[START, 2, b])
                            s0 = math.sin(base[START, 2, b])
                            out_base_vel[p, rec, 0] = c0 * vb[START, 1, b] - s0 * vb[START, 2, b]
                            out_base_vel[p, rec, 1] = s0 * vb[START, 1, b] + c0 * vb[START, 2, b]
                            out_base_vel[p, rec, 2] = vb[START, 0, b]
                            for r_ in range(3):
                                out_base[p, rec, r_] = base[START, r_, b]
                            for j in range(nj):
                                out_theta[p, rec, j] = theta[START, j, b]
                                out_thetad[p, rec, j] = thetad[START, j, b]
                                out_torque[p, rec, j] = tau_phys[j, b]
                            if record_muscles:
                                for j in range(na):
                                    for s in range(2):
                                        out_act[p, rec, j, s] = act[HALF1, j, s, b]
                                        out_len[p, rec, j, s] = lengths[j, s, b]
                                        out_vel[p, rec, j, s] = vel[j, s, b]
                                        out_force[p, rec, j, s] = force[j, s, b]
                                        out_energy_rate[p, rec, j, s] = erate[j, s, b]
                        rec += 1
                    if k == n_steps:
                        break
                # Velocities first, then positions with the new velocities.
                for b in range(BLOCK):
                    for r_ in range(3):
                        vb[dst, r_, b] = vb[src, r_, b] + h * base_acc[r_, b]
                    mid = base[src, 2, b] + 0.5 * h * vb[dst, 0, b]
                    cm = math.cos(mid)
                    sm = math.sin(mid)
                    base[dst, 0, b] = base[src, 0, b] + h * (
                        cm * vb[dst, 1, b] - sm * vb[dst, 2, b]
                    )
                    base[dst, 1, b] = base[src, 1, b] + h * (
                        sm * vb[dst, 1, b] + cm * vb[dst, 2, b]
                    )
                    base[dst, 2, b] = base[src, 2, b] + h * vb[dst, 0, b]
                for j in range(nj):
                    if prescribed[j]:
                        for b in range(BLOCK):
                            theta[dst, j, b], thetad[dst, j, b], _ = _wave(
                                wave_b, two_pi_f, t + h, j, b
                            )
                    else:
                        for b in range(BLOCK):
                            thetad[dst, j, b] = thd[j, b] + h * thetadd[j, b]
                            theta[dst, j, b] = th[j, b] + h * thetad[dst, j, b]
            if k == n_steps:
                break
            final = HALF2 if extrapolate else HALF1
            for b in range(BLOCK):
                combine = extrapolate
                if extrapolate:
                    # Where the two solutions disagree by far more than a smooth step allows
                    # (a muscle crossing the kink of its force-velocity curve, a stop
                    # engaging), extrapolating would amplify the disagreement: keep the two
                    # half steps.
                    for j in range(nj):
                        gap = abs(thetad[HALF2, j, b] - thetad[FULL, j, b])
                        if gap > EXTRAPOLATION_TOLERANCE * (1.0 + abs(thetad[HALF2, j, b])):
                            combine = False
                if combine:
                    for r_ in range(3):
                        base[START, r_, b] = 2.0 * base[HALF2, r_, b] - base[FULL, r_, b]
                        vb[START, r_, b] = 2.0 * vb[HALF2, r_, b] - vb[FULL, r_, b]
                    for j in range(nj):
                        theta[START, j, b] = 2.0 * theta[HALF2, j, b] - theta[FULL, j, b]
                        thetad[START, j, b] = 2.0 * thetad[HALF2, j, b] - thetad[FULL, j, b]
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
                        for r_ in range(3):
                            base[START, r_, b] = 0.0
                            vb[START, r_, b] = 0.0
                        for j in range(nj):
                            theta[START, j, b] = 0.0
                            thetad[START, j, b] = 0.0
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
