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
    FASTMATH,
    LINK_LENGTH,
    W_COS,
    W_SIN,
    WORK_COLUMNS,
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
F_DT, F_W, F_V_REL, F_AMPLITUDE, F_FREQUENCY, F_WAVE_FREQUENCY, F_SLOW_FRACTION = range(7)


@njit(cache=True, fastmath=FASTMATH)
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


@njit(cache=True, fastmath=FASTMATH)
def _points(links, base, theta, out):
    """World positions of the snout tip, every joint and the tail tip."""
    x, y, phi = base[0], base[1], base[2]
    out[0, 0] = x
    out[0, 1] = y
    for i in range(links.shape[0]):
        if i > 0:
            phi -= theta[i - 1]
        x -= links[i, LINK_LENGTH] * math.cos(phi)
        y -= links[i, LINK_LENGTH] * math.sin(phi)
        out[i + 1, 0] = x
        out[i + 1, 1] = y


@njit(cache=True, fastmath=FASTMATH)
def _wave(wave_p, two_pi_f, t, j):
    amp = wave_p[j, 0]
    arg = two_pi_f * t - wave_p[j, 1]
    return amp * math.sin(arg), amp * two_pi_f * math.cos(arg), -amp * two_pi_f**2 * math.sin(arg)


# Largest disagreement between the full step and the two half steps, as a fraction of
# 1 + |joint velocity in rad/s|, for which the step is extrapolated.
EXTRAPOLATION_TOLERANCE = 0.02
# Slots of the per-particle state arrays: the state at the step's start, after the full
# step, after the first and after the second half step.
START, FULL, HALF1, HALF2 = 0, 1, 2, 3


@njit(cache=True, parallel=True, fastmath=FASTMATH)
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
    """Simulate ``P = muscles.shape[0]`` particles for ``iset[I_N_STEPS]`` steps.

    Records every ``iset[I_RECORD_EVERY]`` steps (and the last state) into the ``out_*``
    arrays; ``out_act`` .. ``out_energy_rate`` may have zero time length to skip muscle
    recording. ``out_ok[p]`` is False when particle p's state stopped being finite (its
    remaining records are NaN).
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
    two_pi_f = 2.0 * math.pi * fset[F_WAVE_FREQUENCY]
    record_muscles = out_act.shape[1] > 0
    # Stages (source slot, target slot, step fraction, time offset as a fraction of dt).
    if extrapolate:
        stages = np.array(
            [[START, HALF1, 0.5, 0.0], [HALF1, HALF2, 0.5, 0.5], [START, FULL, 1.0, 0.0]]
        )
    else:
        stages = np.array([[START, HALF1, 1.0, 0.0]])
    for p in prange(n_particles):
        base = np.empty((4, 3))
        vb = np.empty((4, 3))
        theta = np.empty((4, nj))
        thetad = np.empty((4, nj))
        act = np.empty((4, na, 2))
        base[START] = q0[p, :3]
        theta[START] = q0[p, 3:]
        phi = q0[p, 2]
        vb[START, 0] = v0[p, 2]
        vb[START, 1] = math.cos(phi) * v0[p, 0] + math.sin(phi) * v0[p, 1]
        vb[START, 2] = -math.sin(phi) * v0[p, 0] + math.cos(phi) * v0[p, 1]
        thetad[START] = v0[p, 3:]
        act[START] = a0[p]
        stim = np.zeros((na, 2))
        lengths = np.zeros((na, 2))
        l_prev = np.empty((na, 2))
        vel = np.zeros((na, 2))
        force = np.zeros((na, 2))
        erate = np.zeros((na, 2))
        energy = np.zeros((na, 2))
        tau = np.zeros(nj)
        tau_phys = np.zeros(nj)
        armature = np.zeros(nj)
        prescribed = np.zeros(nj, dtype=np.bool_)
        if mode == MODE_PRESCRIBED:
            prescribed[:na] = True
        qdd_presc = np.zeros(nj)
        work = np.zeros((n_links, WORK_COLUMNS))
        work_ia = np.empty((n_links, 3, 3))
        scratch = np.empty((5, 3))
        base_acc = np.empty(3)
        thetadd = np.empty(nj)
        tau_out = np.empty(nj)
        points = np.empty((n_links + 1, 2))
        muscle_p = muscles[p]
        wave_p = wave[p]
        for j in range(na):
            tan_h = math.tan(0.5 * theta[START, j])
            l_prev[j, 0] = joints[j, JOINT_REST_LENGTH] - muscle_p[j, MUSCLE_R] * tan_h
            l_prev[j, 1] = joints[j, JOINT_REST_LENGTH] + muscle_p[j, MUSCLE_R] * tan_h
        out_ok[p] = True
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
                        th[j], thd[j], qdd_presc[j] = _wave(wave_p, two_pi_f, t, j)
                joint_rotations(th, work)
                # Stimulation and activation. With no stimulation the exact update is a
                # plain decay: one exponential for all muscles.
                decay_unstimulated = math.exp(-B_ACTIVATION * h / T_ACTIVATION)
                for j in range(na):
                    for s in range(2):
                        a = act[src, j, s]
                        if mode == MODE_MUSCLE:
                            if stim_bursts:
                                u = half_sine_burst_kernel(
                                    t - time_lag[p],
                                    fset[F_FREQUENCY],
                                    onsets[j, s],
                                    duty[j],
                                    fset[F_AMPLITUDE],
                                )
                            else:
                                u = table[min(k, table.shape[0] - 1), j, s]
                            stim[j, s] = u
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
                        act[dst, j, s] = a
                # Joint torques, and the damping d and stiffness k treated implicitly.
                for j in range(nj):
                    k_spring = joints[j, JOINT_STIFFNESS]
                    b = joints[j, JOINT_DAMPING]
                    tq = -k_spring * th[j] - b * thd[j]
                    stiff = k_spring
                    damp = b
                    # Mechanical stop: a stiff spring and damper beyond the joint's range.
                    excess = abs(th[j]) - joints[j, JOINT_LIMIT]
                    if excess > 0.0:
                        k_stop = joints[j, JOINT_LIMIT_STIFFNESS]
                        b_stop = joints[j, JOINT_LIMIT_DAMPING]
                        tq -= math.copysign(k_stop * excess, th[j]) + b_stop * thd[j]
                        stiff += k_stop
                        damp += b_stop
                    if j < na and mode == MODE_MUSCLE:
                        f_max = muscle_p[j, MUSCLE_F_MAX]
                        l_opt = muscle_p[j, MUSCLE_L_OPT]
                        r = muscle_p[j, MUSCLE_R]
                        tan_h = -work[j + 1, W_SIN] / (1.0 + work[j + 1, W_COS])  # tan(theta/2)
                        sec2 = 1.0 + tan_h * tan_h
                        d = joints[j, JOINT_REST_LENGTH]
                        lengths[j, 0] = d - r * tan_h
                        lengths[j, 1] = d + r * tan_h
                        if velocity_fd and k > 0:
                            vel[j, 0] = (l_prev[j, 0] - lengths[j, 0]) / h
                            vel[j, 1] = (l_prev[j, 1] - lengths[j, 1]) / h
                        else:
                            vel[j, 0] = 0.5 * r * sec2 * thd[j]
                            vel[j, 1] = -vel[j, 0]
                        dfdl_sum = 0.0
                        dfdv_sum = 0.0
                        for s in range(2):
                            f_ce, f_pe, dfdl, dfdv = _muscle(
                                act[dst, j, s], lengths[j, s], vel[j, s], f_max, l_opt, w, v_rel
                            )
                            force[j, s] = f_ce + f_pe
                            dfdl_sum += dfdl
                            dfdv_sum += dfdv
                            if energy_model >= 0 and dst != FULL:
                                rates = metabolic_rate_kernel(
                                    energy_model,
                                    stim[j, s],
                                    act[dst, j, s],
                                    lengths[j, s],
                                    vel[j, s],
                                    f_ce,
                                    f_ce + f_pe,
                                    f_max,
                                    l_opt,
                                    w,
                                    v_rel,
                                    fset[F_SLOW_FRACTION],
                                    clamp,
                                )
                                if dst == HALF1:
                                    erate[j, s] = rates[3]
                                energy[j, s] += rates[3] * h
                            l_prev[j, s] = lengths[j, s]
                        arm2 = 0.25 * r * r * sec2
                        tq += 0.5 * r * (force[j, 0] - force[j, 1])
                        stiff += max(0.0, arm2 * dfdl_sum)
                        damp -= arm2 * dfdv_sum
                    elif j < na and mode == MODE_PD:
                        target, target_rate, _ = _wave(wave_p, two_pi_f, t, j)
                        tq += gains[j, 0] * (target - th[j]) + gains[j, 1] * (target_rate - thd[j])
                        stiff += gains[j, 0]
                        damp += gains[j, 1]
                    if dst == HALF1:
                        tau_phys[j] = tq
                    tau[j] = tq - h * stiff * thd[j]
                    armature[j] = h * damp + h * h * stiff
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
                    work_ia,
                    scratch,
                    base_acc,
                    thetadd,
                    tau_out,
                )
                if dst == HALF1:
                    for j in range(na):
                        if prescribed[j]:
                            tau_phys[j] = tau_out[j]
                    if k % record_every == 0 or k == n_steps:
                        _points(links, base[START], theta[START], points)
                        out_base[p, rec] = base[START]
                        c0 = math.cos(base[START, 2])
                        s0 = math.sin(base[START, 2])
                        out_base_vel[p, rec, 0] = c0 * vb[START, 1] - s0 * vb[START, 2]
                        out_base_vel[p, rec, 1] = s0 * vb[START, 1] + c0 * vb[START, 2]
                        out_base_vel[p, rec, 2] = vb[START, 0]
                        out_theta[p, rec] = theta[START]
                        out_thetad[p, rec] = thetad[START]
                        out_torque[p, rec] = tau_phys
                        out_points[p, rec] = points
                        if record_muscles:
                            out_act[p, rec] = act[HALF1]
                            out_len[p, rec] = lengths
                            out_vel[p, rec] = vel
                            out_force[p, rec] = force
                            out_energy_rate[p, rec] = erate
                        rec += 1
                    if k == n_steps:
                        break
                # Velocities first, then positions with the new velocities.
                for r_ in range(3):
                    vb[dst, r_] = vb[src, r_] + h * base_acc[r_]
                for j in range(nj):
                    if prescribed[j]:
                        theta[dst, j], thetad[dst, j], _ = _wave(wave_p, two_pi_f, t + h, j)
                    else:
                        thetad[dst, j] = thd[j] + h * thetadd[j]
                        theta[dst, j] = th[j] + h * thetad[dst, j]
                mid = base[src, 2] + 0.5 * h * vb[dst, 0]
                base[dst, 0] = base[src, 0] + h * (
                    math.cos(mid) * vb[dst, 1] - math.sin(mid) * vb[dst, 2]
                )
                base[dst, 1] = base[src, 1] + h * (
                    math.sin(mid) * vb[dst, 1] + math.cos(mid) * vb[dst, 2]
                )
                base[dst, 2] = base[src, 2] + h * vb[dst, 0]
            if k == n_steps:
                break
            final = HALF2 if extrapolate else HALF1
            combine = extrapolate
            if extrapolate:
                # Where the two solutions disagree by far more than a smooth step allows (a
                # muscle crossing the kink of its force-velocity curve, a stop engaging),
                # extrapolating would amplify the disagreement: keep the two half steps.
                for j in range(nj):
                    gap = abs(thetad[HALF2, j] - thetad[FULL, j])
                    if gap > EXTRAPOLATION_TOLERANCE * (1.0 + abs(thetad[HALF2, j])):
                        combine = False
            for r_ in range(3):
                if combine:
                    base[START, r_] = 2.0 * base[HALF2, r_] - base[FULL, r_]
                    vb[START, r_] = 2.0 * vb[HALF2, r_] - vb[FULL, r_]
                else:
                    base[START, r_] = base[final, r_]
                    vb[START, r_] = vb[final, r_]
            for j in range(nj):
                if combine:
                    theta[START, j] = 2.0 * theta[HALF2, j] - theta[FULL, j]
                    thetad[START, j] = 2.0 * thetad[HALF2, j] - thetad[FULL, j]
                else:
                    theta[START, j] = theta[final, j]
                    thetad[START, j] = thetad[final, j]
            act[START] = act[final]
            finite = math.isfinite(base[START, 0]) and math.isfinite(base[START, 1])
            for j in range(nj):
                if not (math.isfinite(theta[START, j]) and abs(theta[START, j]) < math.pi):
                    finite = False
            if not finite:
                out_ok[p] = False
                for kk in range(rec, out_base.shape[1]):
                    out_base[p, kk, :] = np.nan
                    out_base_vel[p, kk, :] = np.nan
                    out_theta[p, kk, :] = np.nan
                    out_thetad[p, kk, :] = np.nan
                    out_points[p, kk] = np.nan
                break
        out_energy[p] = energy
