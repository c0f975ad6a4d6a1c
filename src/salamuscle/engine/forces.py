"""Forces of one stage on a block of particles (numba): stimulation and activation, muscle
forces and joint torques, springs, dampers and stops, the PD controller, energy rates.

Every function reads and writes the block arena of `salamuscle.engine.lanes`; joint j's
rows lie in record j + 1. Torques are in N*m, > 0 increasing theta; muscle lengths in m,
velocities in m/s (> 0 shortening), forces in N, energy rates in W.
"""

import math

from numba import njit

from salamuscle.base.vecmath import ERROR_MODEL, FASTMATH
from salamuscle.engine.lanes import (
    ACT_EVAL,
    ACT_FAST_EVAL,
    ACT_FAST_USED,
    ACT_USED,
    ARM_R,
    DAMP,
    ENERGY,
    ENERGY_RATE,
    F_ACTIVE,
    F_LENGTH,
    F_MAX,
    FAST_FRACTION,
    FIBRE_EV,
    FIBRE_HAT,
    FIBRE_V,
    FIBRE_V_EV,
    FORCE,
    L_BETA,
    L_LAG,
    L_OPT,
    LANES,
    LENGTH,
    LENGTH_PREV,
    MTU_A,
    MTU_B,
    MTU_L_EV,
    ROT_COS,
    ROT_SIN,
    START,
    STIFF,
    STIM,
    T_SWITCH,
    TAU_APPLIED,
    TAU_CMD,
    TAU_NEXT,
    TAU_PHYS,
    TAU_SHIFT,
    TAU_STEP,
    TENDON_SLACK,
    TH_EVAL,
    THD_EVAL,
    THETAD,
    TISSUE_C,
    TISSUE_K,
    VELOCITY,
    WAVE_AMP,
    WAVE_PHASE,
    at,
    lane_at,
)
from salamuscle.model.emg import half_sine_burst_kernel
from salamuscle.model.energy import (
    BHARGAVA_2004,
    UMBERGER_2003,
    UMBERGER_2010,
    metabolic_rate_given_fl_kernel,
)
from salamuscle.model.fibres import (
    FAST_SPEED_RATIO,
    T_ACTIVATION_FAST,
    fibre_state_steeper_kernel,
    recruitment_kernel,
)
from salamuscle.model.joint import length_rate_kernel, moment_arm_kernel, muscle_lengths_kernel
from salamuscle.model.muscle import (
    B_ACTIVATION,
    T_ACTIVATION,
    activation_step_euler_kernel,
    activation_step_exact_kernel,
    force_length_kernel,
)
from salamuscle.model.tendon import unit_side_kernel
from salamuscle.model.wave import joint_wave_kernel

MODE_MUSCLE, MODE_PRESCRIBED, MODE_PD, MODE_TORQUE = 0, 1, 2, 3
# How `stimulate` stimulates (`salamuscle.engine.batch` packs the kind).
STIM_BURSTS, STIM_TABLE, STIM_CPG, STIM_HELD = 0, 1, 2, 3
JOINT_STIFFNESS, JOINT_DAMPING, JOINT_REST_LENGTH, JOINT_LIMIT, JOINT_LIMIT_STIFFNESS = range(5)
JOINT_LIMIT_DAMPING = 5
JOINT_ARMATURE = 6  # kg*m^2: a motor's rotor inertia seen through its gearbox
JOINT_COLUMNS = 7


# Inside loops over lanes every call is inlined (`inline="always"` on the kernels): numba
# compiles each function on its own, LLVM never inlines a call, and a loop with a call in
# it is not vectorised.
@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def stimulate(arena, lane, n_muscle_joints, stimulation, t_stim):
    """Stimulation (`STIM`) of every muscle at ``t_stim`` (s) minus the lane's time lag
    (`L_LAG`). ``stimulation`` is (kind, onsets, duty, frequency, amplitude, table,
    table_t0, table_dt): the reconstructed bursts (kind `STIM_BURSTS`), the table (rows at
    ``table_t0`` + k ``table_dt`` s) interpolated linearly, or (`STIM_HELD`) the rows as
    they were loaded."""
    kind, onsets, duty, frequency, amplitude, table, table_t0, table_dt = stimulation
    if kind == STIM_HELD:
        return
    if kind == STIM_BURSTS:
        for j in range(n_muscle_joints):
            duty_j = duty[j]
            for s in range(2):
                onset = onsets[j, s]
                for b in range(LANES):
                    arena[at(j + 1, STIM + s) + b] = half_sine_burst_kernel(
                        t_stim - lane[lane_at(L_LAG) + b], frequency, onset, duty_j, amplitude
                    )
        return
    last = table.shape[0] - 1
    for j in range(n_muscle_joints):
        for s in range(2):
            for b in range(LANES):
                row = (t_stim - lane[lane_at(L_LAG) + b] - table_t0) / table_dt
                row = min(max(row, 0.0), float(last))
                i = int(row)
                i_next = min(i + 1, last)
                frac = row - i
                arena[at(j + 1, STIM + s) + b] = (1.0 - frac) * table[i, j, s] + frac * table[
                    i_next, j, s
                ]


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def activate(arena, n_muscle_joints, euler_activation, h_act, types):
    """The activation (`ACT_EVAL`, in place) after ``h_act`` s with the stimulation (`STIM`)
    held: the exact update, or explicit Euler. With fibre ``types`` (`salamuscle.model.fibres`),
    `ACT_EVAL` is the slow fibres', driven by their recruited share of the stimulation,
    and `ACT_FAST_EVAL` the fast fibres', with their own time constant."""
    for j in range(n_muscle_joints):
        for s in range(2):
            for b in range(LANES):
                u = arena[at(j + 1, STIM + s) + b]
                u_slow, u_fast = recruitment_kernel(u) if types else (u, 0.0)
                a = arena[at(j + 1, ACT_EVAL + s) + b]
                a_euler = activation_step_euler_kernel(a, u_slow, h_act, B_ACTIVATION, T_ACTIVATION)
                a_exact = activation_step_exact_kernel(a, u_slow, h_act, B_ACTIVATION, T_ACTIVATION)
                arena[at(j + 1, ACT_EVAL + s) + b] = a_euler if euler_activation else a_exact
                if types:
                    a = arena[at(j + 1, ACT_FAST_EVAL + s) + b]
                    a_euler = activation_step_euler_kernel(
                        a, u_fast, h_act, B_ACTIVATION, T_ACTIVATION_FAST
                    )
                    a_exact = activation_step_exact_kernel(
                        a, u_fast, h_act, B_ACTIVATION, T_ACTIVATION_FAST
                    )
                    arena[at(j + 1, ACT_FAST_EVAL + s) + b] = (
                        a_euler if euler_activation else a_exact
                    )


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def joint_torques(
    mode,
    joints,
    gains,
    n_muscle_joints,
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
):
    """Joint torques (`TAU_PHYS`) at the evaluated joint state (`TH_EVAL`, `THD_EVAL`, with
    its `joint_rotations`) and activation (`ACT_EVAL`), and the damping (`DAMP`) and
    stiffness (`STIFF`) treated implicitly: springs, dampers, stops, the joints' parallel
    tissue (`TISSUE_K`, `TISSUE_C`), and the muscles (their
    lengths, velocities and forces are kept), the PD controller or the motors' torques
    (`TAU_STEP`, the torque mode). With ``use_fd`` the muscle velocities are finite
    differences of the lengths over the stage's beta; with ``consistent`` the muscles act
    through the arm r/2 sec^2(theta/2) instead of r/2 (`salamuscle.model.joint.moment_arm`); with
    ``tendons`` they are muscle-tendon units (`muscle_tendon_torques`); with ``types`` each is
    slow and fast fibres (`salamuscle.model.fibres`)."""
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
    # The body's parallel tissue acts whatever drives the joint.
    for j in range(n_muscle_joints):
        r_ = j + 1
        for b in range(LANES):
            k_tissue = arena[at(r_, TISSUE_K) + b]
            c_tissue = arena[at(r_, TISSUE_C) + b]
            arena[at(r_, TAU_PHYS) + b] -= (
                k_tissue * arena[at(r_, TH_EVAL) + b] + c_tissue * arena[at(r_, THD_EVAL) + b]
            )
            arena[at(r_, STIFF) + b] += k_tissue
            arena[at(r_, DAMP) + b] += c_tissue
    if mode == MODE_MUSCLE and tendons:
        muscle_tendon_torques(joints, n_muscle_joints, arena, lane, w, v_rel, consistent, types)
    elif mode == MODE_MUSCLE:
        for j in range(n_muscle_joints):
            r_ = j + 1
            d = joints[j, JOINT_REST_LENGTH]
            for b in range(LANES):
                r = arena[at(r_, ARM_R) + b]
                tan_half = -arena[at(r_, ROT_SIN) + b] / (1.0 + arena[at(r_, ROT_COS) + b])
                l_left, l_right = muscle_lengths_kernel(tan_half, d, r)
                rate = length_rate_kernel(tan_half, r)
                v_analytic = rate * arena[at(r_, THD_EVAL) + b]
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
                fast_left = arena[at(r_, ACT_FAST_EVAL) + b] if types else 0.0
                fast_right = arena[at(r_, ACT_FAST_EVAL + 1) + b] if types else 0.0
                if types:
                    arena[at(r_, ACT_FAST_USED) + b] = fast_left
                    arena[at(r_, ACT_FAST_USED + 1) + b] = fast_right
                fast = arena[at(r_, FAST_FRACTION) + b]
                f_max = arena[at(r_, F_MAX) + b]
                l_opt = arena[at(r_, L_OPT) + b]
                # The muscle's force below computes the same f_l: LLVM computes it once.
                arena[at(r_, F_LENGTH) + b] = force_length_kernel(l_left, l_opt, w)
                arena[at(r_, F_LENGTH + 1) + b] = force_length_kernel(l_right, l_opt, w)
                # The damping is the steeper force-velocity slope at the evaluated velocity
                # and at the step's start (slot START): where the two lie on either side
                # of the kink at v = 0, BDF2 with the shallower one rings at the step rate
                # (docs/engine.md, "The force-velocity kink").
                v_start = rate * arena[at(r_, THETAD + START) + b]
                fl_ce, fl_pe, dl_dl, dl_dv = fibre_state_steeper_kernel(
                    types, a_left, fast_left, fast, l_left, v_left, v_start, f_max, l_opt, w, v_rel
                )
                fr_ce, fr_pe, dr_dl, dr_dv = fibre_state_steeper_kernel(
                    types,
                    a_right,
                    fast_right,
                    fast,
                    l_right,
                    v_right,
                    -v_start,
                    f_max,
                    l_opt,
                    w,
                    v_rel,
                )
                arena[at(r_, F_ACTIVE) + b] = fl_ce
                arena[at(r_, F_ACTIVE + 1) + b] = fr_ce
                f_left = fl_ce + fl_pe
                f_right = fr_ce + fr_pe
                arena[at(r_, FORCE) + b] = f_left
                arena[at(r_, FORCE + 1) + b] = f_right
                arm = moment_arm_kernel(tan_half, r, consistent)
                arena[at(r_, TAU_PHYS) + b] += arm * (f_left - f_right)
                # The torque's derivatives: dl_left/dtheta = -rate, dl_right/dtheta = rate,
                # and dv/dtheta' likewise with the opposite signs; the consistent arm
                # grows with the bend, d(arm)/dtheta = rate tan(theta/2). Only a positive
                # stiffness is treated implicitly (max() is a call).
                arm_slope = rate * tan_half if consistent else 0.0
                k_muscle = arm * rate * (dl_dl + dr_dl) - arm_slope * (f_left - f_right)
                arena[at(r_, STIFF) + b] += k_muscle if k_muscle > 0.0 else 0.0
                arena[at(r_, DAMP) + b] -= arm * rate * (dl_dv + dr_dv)
    elif mode == MODE_TORQUE:  # the motors' torques: explicit, nothing to linearise
        for j in range(n_muscle_joints):
            for b in range(LANES):
                arena[at(j + 1, TAU_PHYS) + b] += arena[at(j + 1, TAU_STEP) + b]
    elif mode == MODE_PD:
        for j in range(n_muscle_joints):
            r_ = j + 1
            for b in range(LANES):
                target, target_rate, _ = joint_wave_kernel(
                    arena[at(r_, WAVE_AMP) + b], arena[at(r_, WAVE_PHASE) + b], two_pi_f, t
                )
                arena[at(r_, TAU_PHYS) + b] += gains[j, 0] * (
                    target - arena[at(r_, TH_EVAL) + b]
                ) + gains[j, 1] * (target_rate - arena[at(r_, THD_EVAL) + b])
                arena[at(r_, STIFF) + b] += gains[j, 0]
                arena[at(r_, DAMP) + b] += gains[j, 1]


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def muscle_tendon_torques(joints, n_muscle_joints, arena, lane, w, v_rel, consistent, types):
    """The muscles as muscle-tendon units (`salamuscle.model.tendon`): from the evaluated joint
    state, the fibres' evaluated lengths and velocities (`FIBRE_EV`, `FIBRE_V_EV`) and the
    lengths their update starts from (`FIBRE_HAT`), the tendons' forces into `TAU_PHYS`,
    what the units' relaxation over the step adds (`TAU_SHIFT`), their stiffness in series
    with the fibres' damping (`STIFF`), and each fibre's update (`MTU_A`, `MTU_B`,
    `MTU_L_EV`). A unit of zero slack length is the thesis' rigid muscle. The recorded
    length and velocity are the fibre's, its force the tendon's."""
    for j in range(n_muscle_joints):
        r_ = j + 1
        d = joints[j, JOINT_REST_LENGTH]
        for b in range(LANES):
            r = arena[at(r_, ARM_R) + b]
            tan_half = -arena[at(r_, ROT_SIN) + b] / (1.0 + arena[at(r_, ROT_COS) + b])
            l_left, l_right = muscle_lengths_kernel(tan_half, d, r)
            rate = length_rate_kernel(tan_half, r)
            v_mtu = rate * arena[at(r_, THD_EVAL) + b]
            v_start = rate * arena[at(r_, THETAD + START) + b]
            beta = lane[lane_at(L_BETA) + b]
            f_max = arena[at(r_, F_MAX) + b]
            l_fibre_opt = arena[at(r_, L_OPT) + b]
            slack = arena[at(r_, TENDON_SLACK) + b]
            a_left = arena[at(r_, ACT_EVAL) + b]
            a_right = arena[at(r_, ACT_EVAL + 1) + b]
            fast_left = arena[at(r_, ACT_FAST_EVAL) + b] if types else 0.0
            fast_right = arena[at(r_, ACT_FAST_EVAL + 1) + b] if types else 0.0
            fast = arena[at(r_, FAST_FRACTION) + b]
            sl, fl_ce, pl, kl, cl, al, bl = unit_side_kernel(
                types,
                a_left,
                fast_left,
                fast,
                l_left,
                v_mtu,
                v_start,
                arena[at(r_, FIBRE_EV) + b],
                arena[at(r_, FIBRE_V_EV) + b],
                arena[at(r_, FIBRE_V + 2 * START) + b],
                arena[at(r_, FIBRE_HAT) + b],
                beta,
                f_max,
                l_fibre_opt,
                slack,
                w,
                v_rel,
            )
            sr, fr_ce, pr, kr, cr, ar, br = unit_side_kernel(
                types,
                a_right,
                fast_right,
                fast,
                l_right,
                -v_mtu,
                -v_start,
                arena[at(r_, FIBRE_EV + 1) + b],
                arena[at(r_, FIBRE_V_EV + 1) + b],
                arena[at(r_, FIBRE_V + 2 * START + 1) + b],
                arena[at(r_, FIBRE_HAT + 1) + b],
                beta,
                f_max,
                l_fibre_opt,
                slack,
                w,
                v_rel,
            )
            rigid = slack <= 0.0
            arena[at(r_, LENGTH) + b] = l_left if rigid else arena[at(r_, FIBRE_EV) + b]
            arena[at(r_, LENGTH + 1) + b] = l_right if rigid else arena[at(r_, FIBRE_EV + 1) + b]
            arena[at(r_, VELOCITY) + b] = v_mtu if rigid else arena[at(r_, FIBRE_V_EV) + b]
            arena[at(r_, VELOCITY + 1) + b] = -v_mtu if rigid else arena[at(r_, FIBRE_V_EV + 1) + b]
            arena[at(r_, ACT_USED) + b] = a_left
            arena[at(r_, ACT_USED + 1) + b] = a_right
            if types:
                arena[at(r_, ACT_FAST_USED) + b] = fast_left
                arena[at(r_, ACT_FAST_USED + 1) + b] = fast_right
            arena[at(r_, F_ACTIVE) + b] = fl_ce
            arena[at(r_, F_ACTIVE + 1) + b] = fr_ce
            arena[at(r_, FORCE) + b] = sl
            arena[at(r_, FORCE + 1) + b] = sr
            arena[at(r_, MTU_A) + b] = al
            arena[at(r_, MTU_A + 1) + b] = ar
            arena[at(r_, MTU_B) + b] = bl
            arena[at(r_, MTU_B + 1) + b] = br
            arena[at(r_, MTU_L_EV) + b] = l_left
            arena[at(r_, MTU_L_EV + 1) + b] = l_right
            arm = moment_arm_kernel(tan_half, r, consistent)
            arena[at(r_, TAU_PHYS) + b] += arm * (sl - sr)
            arena[at(r_, TAU_SHIFT) + b] = arm * ((pl - sl) - (pr - sr))
            # As the rigid muscle's (joint_torques), with the units' slopes in length.
            arm_slope = rate * tan_half if consistent else 0.0
            k_units = arm * rate * (kl + kr) - arm_slope * (sl - sr)
            arena[at(r_, STIFF) + b] += k_units if k_units > 0.0 else 0.0
            arena[at(r_, DAMP) + b] += arm * rate * (cl + cr)


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def motor_step(arena, n_joints, t, h, decay, mean_factor):
    """The torque mode's motors over the step from ``t`` (s) of length ``h`` (s): each
    takes its next command once ``t`` reaches its switch time, and its applied torque
    follows the command with a first-order lag (``decay`` = exp(-h/T), ``mean_factor`` =
    T/h (1 - decay), both 0 without a lag). The step's torque (`TAU_STEP`) is the lagged
    torque's exact mean over the step, the command held."""
    for j in range(n_joints):
        r_ = j + 1
        for b in range(LANES):
            switch = t + 0.5 * h >= arena[at(r_, T_SWITCH) + b]
            command = arena[at(r_, TAU_NEXT) + b] if switch else arena[at(r_, TAU_CMD) + b]
            arena[at(r_, TAU_CMD) + b] = command
            gap = arena[at(r_, TAU_APPLIED) + b] - command
            arena[at(r_, TAU_STEP) + b] = command + gap * mean_factor
            arena[at(r_, TAU_APPLIED) + b] = command + gap * decay


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def energy_rates(
    model, n_muscle_joints, arena, w, v_rel, slow_fraction, clamp, energy_h, tendons, types
):
    """Metabolic rate (`ENERGY_RATE`, W) of every muscle from the last force evaluation;
    `ENERGY` += rate * ``energy_h``. With fibre ``types`` the model sees the muscle's own
    slow share, its fast fibres' v_max and their force-weighted activation, instead of the
    one population's ``slow_fraction`` and ``v_rel``. Without ``tendons`` the force-length
    factor is the force evaluation's (`F_LENGTH`); with them, the fibre's, computed here."""
    # One loop per model, each with its model a constant: a loop whose lanes may take any
    # model's branch computes them all (its vector body cannot branch).
    if model == UMBERGER_2003:
        _energy_rates_of(
            UMBERGER_2003,
            n_muscle_joints,
            arena,
            w,
            v_rel,
            slow_fraction,
            clamp,
            energy_h,
            tendons,
            types,
        )
    elif model == UMBERGER_2010:
        _energy_rates_of(
            UMBERGER_2010,
            n_muscle_joints,
            arena,
            w,
            v_rel,
            slow_fraction,
            clamp,
            energy_h,
            tendons,
            types,
        )
    else:
        _energy_rates_of(
            BHARGAVA_2004,
            n_muscle_joints,
            arena,
            w,
            v_rel,
            slow_fraction,
            clamp,
            energy_h,
            tendons,
            types,
        )


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def _energy_rates_of(
    model, n_muscle_joints, arena, w, v_rel, slow_fraction, clamp, energy_h, tendons, types
):
    v_fast = FAST_SPEED_RATIO * v_rel if types else v_rel
    for j in range(n_muscle_joints):
        r_ = j + 1
        for s in range(2):
            for b in range(LANES):
                fast = arena[at(r_, FAST_FRACTION) + b]
                a_slow = arena[at(r_, ACT_USED + s) + b]
                a_mix = (1.0 - fast) * a_slow + fast * arena[at(r_, ACT_FAST_USED + s) + b]
                length = arena[at(r_, LENGTH + s) + b]
                l_opt = arena[at(r_, L_OPT) + b]
                f_l = (
                    force_length_kernel(length, l_opt, w)
                    if tendons
                    else arena[at(r_, F_LENGTH + s) + b]
                )
                rates = metabolic_rate_given_fl_kernel(
                    model,
                    arena[at(r_, STIM + s) + b],
                    a_mix if types else a_slow,
                    length,
                    arena[at(r_, VELOCITY + s) + b],
                    arena[at(r_, F_ACTIVE + s) + b],
                    arena[at(r_, FORCE + s) + b],
                    arena[at(r_, F_MAX) + b],
                    l_opt,
                    f_l,
                    v_fast,
                    (1.0 - fast) if types else slow_fraction,
                    clamp,
                )
                arena[at(r_, ENERGY_RATE + s) + b] = rates[3]
                arena[at(r_, ENERGY + s) + b] += rates[3] * energy_h
