"""Forces of one stage on a block of particles (numba): stimulation and activation, muscle
forces and joint torques, springs, dampers and stops, the PD controller, energy rates.

Every function reads and writes the block arena of `salamuscle.engine.lanes`; joint j's
rows lie in record j + 1. Torques are in N*m, > 0 increasing theta; muscle lengths in m,
velocities in m/s (> 0 shortening), forces in N, energy rates in W.
"""

import math

from numba import njit

from salamuscle.emg import half_sine_burst_kernel
from salamuscle.energy import metabolic_rate_kernel
from salamuscle.engine.lanes import (
    ACT_EVAL,
    ACT_USED,
    ARM_R,
    DAMP,
    ENERGY,
    ENERGY_RATE,
    F_ACTIVE,
    F_MAX,
    FORCE,
    L_BETA,
    L_LAG,
    L_OPT,
    LANES,
    LENGTH,
    LENGTH_PREV,
    STIFF,
    STIM,
    TAU_PHYS,
    TH_EVAL,
    THD_EVAL,
    VELOCITY,
    W_COS,
    W_SIN,
    WAVE_AMP,
    WAVE_PHASE,
    at,
    lane_at,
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
from salamuscle.vecmath import ERROR_MODEL, FASTMATH, sin_cos_any

MODE_MUSCLE, MODE_PRESCRIBED, MODE_PD = 0, 1, 2
JOINT_STIFFNESS, JOINT_DAMPING, JOINT_REST_LENGTH, JOINT_LIMIT, JOINT_LIMIT_STIFFNESS = range(5)
JOINT_LIMIT_DAMPING = 5
JOINT_COLUMNS = 6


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


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def wave(arena, two_pi_f, t, j, b):
    """Angle, rate and acceleration of joint j's prescribed wave A sin(2 pi f t - Phi) in
    lane b."""
    amp = arena[at(j + 1, WAVE_AMP) + b]
    s, c = sin_cos_any(two_pi_f * t - arena[at(j + 1, WAVE_PHASE) + b])
    return amp * s, amp * two_pi_f * c, -amp * two_pi_f * two_pi_f * s


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def activate(
    arena,
    lane,
    n_muscle_joints,
    table,
    i_row,
    i_next,
    frac,
    onsets,
    duty,
    t_stim,
    frequency,
    amplitude,
    stim_bursts,
    euler_activation,
    h_act,
):
    """Stimulation (`STIM`) at ``t_stim`` (the reconstructed bursts, each lane shifted by
    its EMG lag, or the table interpolated between rows ``i_row`` and ``i_next``), and the
    activation (`ACT_EVAL`, in place) after ``h_act`` s with the stimulation held."""
    for j in range(n_muscle_joints):
        duty_j = duty[j]
        for s in range(2):
            u_table = (1.0 - frac) * table[i_row, j, s] + frac * table[i_next, j, s]
            onset = onsets[j, s]
            for b in range(LANES):
                u_burst = half_sine_burst_kernel(
                    t_stim - lane[lane_at(L_LAG) + b], frequency, onset, duty_j, amplitude
                )
                u = u_burst if stim_bursts else u_table
                arena[at(j + 1, STIM + s) + b] = u
                a = arena[at(j + 1, ACT_EVAL + s) + b]
                a_euler = activation_step_euler_kernel(a, u, h_act, B_ACTIVATION, T_ACTIVATION)
                a_exact = activation_step_exact_kernel(a, u, h_act, B_ACTIVATION, T_ACTIVATION)
                arena[at(j + 1, ACT_EVAL + s) + b] = a_euler if euler_activation else a_exact


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def joint_torques(mode, joints, gains, n_muscle_joints, arena, lane, w, v_rel, two_pi_f, t, use_fd):
    """Joint torques (`TAU_PHYS`) at the evaluated joint state (`TH_EVAL`, `THD_EVAL`, with
    its `joint_rotations`) and activation (`ACT_EVAL`), and the damping (`DAMP`) and
    stiffness (`STIFF`) treated implicitly: springs, dampers, stops, and the muscles (their
    lengths, velocities and forces are kept) or the PD controller. With ``use_fd`` the
    muscle velocities are finite differences of the lengths over the stage's beta."""
    for j in range(joints.shape[0]):
        r_ = j + 1
        k_spring = joints[j, JOINT_STIFFNESS]
        b_joint = joints[j, JOINT_DAMPING]
        limit = joints[j, JOINT_LIMIT]
        k_stop = joints[j, JOINT_LIMIT_STIFFNESS]
        b_stop = joints[j, JOINT_LIMIT_DAMPING]
        for b in range(LANES):
            th = arena[at(r_, TH_EVAL) + b]
            thd = arena[at(r_, THD_EVAL) + b]
            # Mechanical stop: a stiff spring and damper beyond the joint's range.
            excess = abs(th) - limit
            beyond = excess > 0.0
            stop = math.copysign(k_stop * excess, th) + b_stop * thd
            arena[at(r_, TAU_PHYS) + b] = -k_spring * th - b_joint * thd - (stop if beyond else 0.0)
            arena[at(r_, STIFF) + b] = k_spring + (k_stop if beyond else 0.0)
            arena[at(r_, DAMP) + b] = b_joint + (b_stop if beyond else 0.0)
    if mode == MODE_MUSCLE:
        for j in range(n_muscle_joints):
            r_ = j + 1
            d = joints[j, JOINT_REST_LENGTH]
            for b in range(LANES):
                r = arena[at(r_, ARM_R) + b]
                tan_h = -arena[at(r_, W_SIN) + b] / (1.0 + arena[at(r_, W_COS) + b])
                sec2 = 1.0 + tan_h * tan_h
                l_left = d - r * tan_h
                l_right = d + r * tan_h
                v_analytic = 0.5 * r * sec2 * arena[at(r_, THD_EVAL) + b]
                beta = lane[lane_at(L_BETA) + b]
                v_left_fd = (arena[at(r_, LENGTH_PREV) + b] - l_left) / beta
                v_right_fd = (arena[at(r_, LENGTH_PREV + 1) + b] - l_right) / beta
                v_left = v_left_fd if use_fd else v_analytic
                v_right = v_right_fd if use_fd else -v_analytic
                arena[at(r_, LENGTH) + b] = l_left
                arena[at(r_, LENGTH + 1) + b] = l_right
                arena[at(r_, LENGTH_PREV) + b] = l_left
                arena[at(r_, LENGTH_PREV + 1) + b] = l_right
                arena[at(r_, VELOCITY) + b] = v_left
                arena[at(r_, VELOCITY + 1) + b] = v_right
                a_left = arena[at(r_, ACT_EVAL) + b]
                a_right = arena[at(r_, ACT_EVAL + 1) + b]
                arena[at(r_, ACT_USED) + b] = a_left
                arena[at(r_, ACT_USED + 1) + b] = a_right
                f_max = arena[at(r_, F_MAX) + b]
                l_opt = arena[at(r_, L_OPT) + b]
                fl_ce, fl_pe, dl_dl, dl_dv = _muscle(a_left, l_left, v_left, f_max, l_opt, w, v_rel)
                fr_ce, fr_pe, dr_dl, dr_dv = _muscle(
                    a_right, l_right, v_right, f_max, l_opt, w, v_rel
                )
                arena[at(r_, F_ACTIVE) + b] = fl_ce
                arena[at(r_, F_ACTIVE + 1) + b] = fr_ce
                arena[at(r_, FORCE) + b] = fl_ce + fl_pe
                arena[at(r_, FORCE + 1) + b] = fr_ce + fr_pe
                arm2 = 0.25 * r * r * sec2
                arena[at(r_, TAU_PHYS) + b] += 0.5 * r * (fl_ce + fl_pe - fr_ce - fr_pe)
                # Only a positive stiffness is treated implicitly (max() is a call).
                k_muscle = arm2 * (dl_dl + dr_dl)
                arena[at(r_, STIFF) + b] += k_muscle if k_muscle > 0.0 else 0.0
                arena[at(r_, DAMP) + b] -= arm2 * (dl_dv + dr_dv)
    elif mode == MODE_PD:
        for j in range(n_muscle_joints):
            r_ = j + 1
            for b in range(LANES):
                target, target_rate, _ = wave(arena, two_pi_f, t, j, b)
                arena[at(r_, TAU_PHYS) + b] += gains[j, 0] * (
                    target - arena[at(r_, TH_EVAL) + b]
                ) + gains[j, 1] * (target_rate - arena[at(r_, THD_EVAL) + b])
                arena[at(r_, STIFF) + b] += gains[j, 0]
                arena[at(r_, DAMP) + b] += gains[j, 1]


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def energy_rates(model, n_muscle_joints, arena, w, v_rel, slow_fraction, clamp, energy_h):
    """Metabolic rate (`ENERGY_RATE`, W) of every muscle from the last force evaluation;
    `ENERGY` += rate * ``energy_h``."""
    for j in range(n_muscle_joints):
        r_ = j + 1
        for s in range(2):
            for b in range(LANES):
                rates = metabolic_rate_kernel(
                    model,
                    arena[at(r_, STIM + s) + b],
                    arena[at(r_, ACT_USED + s) + b],
                    arena[at(r_, LENGTH + s) + b],
                    arena[at(r_, VELOCITY + s) + b],
                    arena[at(r_, F_ACTIVE + s) + b],
                    arena[at(r_, FORCE + s) + b],
                    arena[at(r_, F_MAX) + b],
                    arena[at(r_, L_OPT) + b],
                    w,
                    v_rel,
                    slow_fraction,
                    clamp,
                )
                arena[at(r_, ENERGY_RATE + s) + b] = rates[3]
                arena[at(r_, ENERGY + s) + b] += rates[3] * energy_h
