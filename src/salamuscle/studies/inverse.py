"""The inverse (issue 24, docs/timing.md "The inverse"): the stimulation a body needs to
swim the target kinematics, by static optimisation, as OpenSim offers for gait.

1. The target's joint wave is imposed on the robot in water (`simulate(mode="prescribed")`):
   the head and the passive tail move freely, and the engine records the torque each
   actuated joint's motion takes. Over the cycles after the swim's transient, sampled at
   the step and averaged cycle by cycle, that is the **needed torque** of one cycle.
2. The joint's own elements take their share: the tissue's spring and damper, and the
   muscles' passive forces (both muscles, at their lengths, exactly as the engine has
   them). What is left is the **active torque** the two muscles must make.
3. **Static optimisation.** Of the activations (a_left, a_right) in [0, 1] whose active
   torque arm (a_l C_l - a_r C_r) equals the active torque, the one with the least
   a_l^2 + a_r^2. C is a muscle's active force at full activation, F_max f_l(l) f_v(v),
   at its length and velocity. The two muscles pull in opposite directions, so any
   co-contraction adds to both activations without changing the torque: the minimum has
   the antagonist at zero and the agonist at active torque / (arm C), in closed form.
   Minimising the squared stresses (F / PCSA) instead gives the same answer, as would any
   criterion that grows with each activation: on one degree of freedom with one muscle
   per direction the criterion does not matter. Where the agonist would need more than 1,
   or has no force to give (shortening faster than v_max, or slack), the torque it falls
   short by is the **shortfall**.
4. **The stimulation** inverts the activation dynamics (Zajac, `salamuscle.model.muscle`):
   T da/dt = u - (B + (1 - B) u) a gives u = (T da/dt + B a) / (1 - (1 - B) a), with
   da/dt the periodic central difference. Where u would leave [0, 1] (the activation has
   to rise or fall faster than the muscle can), it is clipped and the excess reported.
5. The stimulation's **timing** against the muscle's length is measured with the swims'
   own measure (`salamuscle.analysis.activation_timing`) and checked against the animal's
   pattern (`salamuscle.studies.timing.check_pattern`).
6. **The forward check:** the engine driven by the inferred stimulation (a `RecordedEMG`,
   the set's time lag 0: the stimulation carries its own timing) swims; its error against
   the target says whether the inverse holds.

With series tendons the agonist's tendon force fixes its stretch, so the fibre's length and
velocity follow (`static_optimisation`). With two fibre types (`salamuscle.model.fibres`)
one stimulation drives two activations, each with its own dynamics, so step 4 cannot
invert an activation: `fibre_stimulation` marches through the cycle and picks, step after
step, the stimulation (held over the step) whose two activations give the needed force at
the step's end (dead-beat, a monotone root), until the cycle repeats.

Units: s, rad, N*m, N, m; phases in cycles after the muscle's longest length (negative:
while it lengthens); side 0 is the left muscle, which bends the joint to positive angles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numba import njit

from salamuscle import analysis
from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.base.version import __version__
from salamuscle.fitting.timing_objective import write_reference
from salamuscle.io.output_folder import write_study
from salamuscle.model.emg import ReconstructedEMG, RecordedEMG
from salamuscle.model.fibres import FAST_SPEED_RATIO, T_ACTIVATION_FAST, recruitment_kernel
from salamuscle.model.joint import (
    check_moment_arm,
    moment_arm,
    muscle_lengths,
    muscle_velocities,
    rescaled_w,
)
from salamuscle.model.morphology import Robot
from salamuscle.model.muscle import (
    B_ACTIVATION,
    T_ACTIVATION,
    V_MAX_PER_L_OPT,
    activation_step_exact_kernel,
    force_length,
    force_velocity,
    passive_force,
)
from salamuscle.model.parameters import MuscleParameters
from salamuscle.model.target import Target, target_for_robot
from salamuscle.model.tendon import passive_fibre_length, tendon_length
from salamuscle.model.water import Water
from salamuscle.simulate import default_step, simulate
from salamuscle.studies.timing import PatternCheck, check_pattern

LEFT, RIGHT = 0, 1
# Cycles the one-cycle answer is repeated over for the timing measure, so that a burst
# that wraps round the cycle's end is measured whole.
TIMING_CYCLES = 3
FORWARD_DURATION = analysis.DEFAULT_DURATION  # s, the swim's own protocol
FORWARD_TRANSIENT = analysis.DEFAULT_TRANSIENT


@dataclass(frozen=True)
class NeededMotion:
    """One cycle of the target imposed on the robot: ``time`` (K,) s from 0 to one period
    minus a sample, the actuated joints' ``angle`` and ``rate`` (K, n) rad and rad/s, and
    the ``torque`` (K, n) N*m each joint's motion takes (> 0 bends it to positive angles),
    averaged over the cycles after the transient; ``cycle_spread`` (n,) is the largest
    cycle-to-cycle deviation of that torque from its mean (N*m), how settled the swim was."""

    time: np.ndarray
    angle: np.ndarray
    rate: np.ndarray
    torque: np.ndarray
    cycle_spread: np.ndarray
    frequency: float


def needed_motion(
    robot: Robot,
    target: Target,
    frequency: float = 1.0,
    water: Water | None = None,
    dt: float | None = None,
    duration: float = FORWARD_DURATION,
    transient: float = FORWARD_TRANSIENT,
    motor_armature: float = 0.0,
) -> NeededMotion:
    """Impose ``target``'s joint wave (carried to ``robot``'s joints) at ``frequency`` Hz
    and record the torque its motion takes, sampled at every step ``dt`` (default: the
    robot's swim step), over the whole cycles after ``transient`` s."""
    frequency = float(validation.positive("frequency", frequency, " Hz"))
    target = target_for_robot(robot, target)
    dt = default_step(robot) if dt is None else float(validation.positive("dt", dt, " s"))
    period = 1.0 / frequency
    per_cycle = round(period / dt)
    if abs(per_cycle * dt - period) > 1e-9 * period:
        raise InputError(
            f"the step ({dt:g} s) must divide the period ({period:g} s) for a cycle average."
        )
    traj = simulate(
        robot,
        None,
        duration=duration,
        dt=dt,
        mode="prescribed",
        water=water,
        wave=target.joint_wave(frequency),
        record_interval=dt,
        record_muscles=False,
        energy_model=None,
        motor_armature=motor_armature,
    )
    if not traj.ok[0]:
        raise InputError("the prescribed swim did not stay finite: no torque to invert.")
    n = robot.n_joints
    first = math.ceil(transient * frequency - 1e-9) * per_cycle
    n_cycles = (traj.time.size - 1 - first) // per_cycle
    if n_cycles < 1:
        raise InputError(
            f"the swim of {duration:g} s holds no whole cycle after the {transient:g} s transient."
        )
    span = slice(first, first + n_cycles * per_cycle)
    torque = traj.joint_torque[0, span, :n].reshape(n_cycles, per_cycle, n)
    angle = traj.joint_angles[0, span, :n].reshape(n_cycles, per_cycle, n)
    rate = traj.joint_velocities[0, span, :n].reshape(n_cycles, per_cycle, n)
    mean = torque.mean(axis=0)
    return NeededMotion(
        time=np.arange(per_cycle) * dt,
        angle=angle.mean(axis=0),
        rate=rate.mean(axis=0),
        torque=mean,
        cycle_spread=np.abs(torque - mean).max(axis=(0, 1)),
        frequency=frequency,
    )


@dataclass(frozen=True)
class JointMuscles:
    """The muscle-tendon units of each joint over the cycle, (K, n, 2) unless said: the
    unit's ``length`` (m, the joint geometry's; the rigid muscle's own) and its shortening
    ``velocity`` (m/s), the ``arm`` (K, n) m of F_left - F_right, and the ``tissue`` torque
    (K, n) N*m the joint's parallel spring and damper make."""

    length: np.ndarray
    velocity: np.ndarray
    arm: np.ndarray
    tissue: np.ndarray


def joint_muscles(
    robot: Robot,
    params: MuscleParameters,
    angle: np.ndarray,
    rate: np.ndarray,
    moment_arm_form: str = "thesis",
) -> JointMuscles:
    """The units of set 0 of ``params`` at joint angles ``angle`` and rates ``rate`` (K, n),
    with the engine's geometry (rest length the segment's, `salamuscle.model.joint`)."""
    check_moment_arm(moment_arm_form)
    d = robot.segment_lengths[: robot.n_joints]
    r = params.r[0]
    zero = np.zeros(robot.n_joints)
    k = zero if params.tissue_stiffness is None else params.tissue_stiffness[0]
    c = zero if params.tissue_damping is None else params.tissue_damping[0]
    return JointMuscles(
        length=np.stack(muscle_lengths(angle, d, r), axis=-1),
        velocity=np.stack(muscle_velocities(angle, rate, r), axis=-1),
        arm=moment_arm(angle, r, moment_arm_form),
        tissue=-k * angle - c * rate,
    )


@dataclass(frozen=True)
class Activations:
    """What static optimisation gives, (K, n, 2) unless said: the ``passive_torque``
    (K, n) N*m both units make unstimulated, the ``active_torque`` (K, n) left for the
    activations, the activations ``needed`` (unbounded; inf where the agonist has no force
    to give) and ``clipped`` to [0, 1], the ``shortfall`` torque (K, n) N*m the clipped
    ones leave unmade, and the fibres' ``fibre_length`` (m) and shortening
    ``fibre_velocity`` (m/s), and per fibre type the ``capacity`` at full activation (N;
    (2, K, n, 2): slow, fast) and the agonist's ``active_force`` (N)."""

    passive_torque: np.ndarray
    active_torque: np.ndarray
    needed: np.ndarray
    clipped: np.ndarray
    shortfall: np.ndarray
    fibre_length: np.ndarray
    fibre_velocity: np.ndarray
    capacity: np.ndarray
    active_force: np.ndarray


def static_optimisation(
    params: MuscleParameters,
    muscles: JointMuscles,
    muscle_torque: np.ndarray,
    period: float,
    w: float | None = None,
) -> Activations:
    """The activations of least a_left^2 + a_right^2 by which set 0 of ``params`` makes
    ``muscle_torque`` (K, n) N*m over one cycle of ``period`` s (module docstring), the
    antagonist at zero, with the engine's Hill curves (`salamuscle.model.muscle`,
    v_max = 2 l_opt/s of the fibre) and tendons (`salamuscle.model.tendon`).

    A unit of tendon ratio rho holds a fibre of optimum l_opt/(1 + rho) and a tendon of
    slack length rho l_opt/(1 + rho). Unstimulated, its fibre sits where the tendon and
    the parallel element balance (`passive_fibre_length`). The agonist's tendon carries its
    passive force plus the active torque / arm; the tendon's law gives its stretch, so the
    fibre's length, and the fibre's velocity is that length's periodic rate. A rigid muscle
    (rho 0) is the limit: its fibre is the unit, with the unit's analytic velocity. The
    fibre's own damping (1e-4 F_max/v_max) is left out, below 1e-4 F_max here."""
    w = rescaled_w() if w is None else float(validation.positive("w", w))
    n = muscle_torque.shape[1]
    f_max, l_opt = params.f_max[0][:, None], params.l_opt[0][:, None]
    fibre_opt = params.fibre_optimum[0][:, None]
    slack = l_opt - fibre_opt
    unit = muscles.length
    present = unit > 0.0  # a unit bent to nothing is slack: no force (docs/model.md)
    # Unstimulated: tendon and parallel element balance (both quadratic), or the tendon
    # sits at its slack length and the fibre takes the rest.
    idle = passive_fibre_length(unit, l_opt, params.tendon_ratio[0][:, None], w)
    idle_force = np.where(present, passive_force(np.maximum(idle, 0.0), f_max, fibre_opt, w), 0.0)
    passive_torque = muscles.arm * (idle_force[..., LEFT] - idle_force[..., RIGHT])
    active_torque = muscle_torque - passive_torque
    pushing_left = active_torque >= 0.0
    agonist = np.stack([pushing_left, ~pushing_left], axis=-1)
    force = idle_force + agonist * (np.abs(active_torque) / muscles.arm)[..., None]
    stretch = tendon_length(force, np.maximum(f_max, 1e-300), slack)
    fibre = np.where(agonist, unit - stretch, idle)
    h = period / fibre.shape[0]
    fd_velocity = -(np.roll(fibre, -1, axis=0) - np.roll(fibre, 1, axis=0)) / (2.0 * h)
    velocity = np.where(slack > 0.0, fd_velocity, muscles.velocity)
    safe = np.where(present, np.maximum(fibre, 1e-12), fibre_opt)
    fast = np.zeros(n) if params.fast_fraction is None else params.fast_fraction[0]
    shares = ((1.0 - fast)[:, None], fast[:, None])
    speeds = (V_MAX_PER_L_OPT, FAST_SPEED_RATIO * V_MAX_PER_L_OPT)
    typed = np.stack(
        [
            np.where(
                present,
                share
                * f_max
                * force_length(safe, fibre_opt, w)
                * force_velocity(velocity, speed * fibre_opt),
                0.0,
            )
            for share, speed in zip(shares, speeds, strict=True)
        ]
    )
    capacity = typed.sum(axis=0)
    active_force = np.maximum(
        force - np.where(present, passive_force(safe, f_max, fibre_opt, w), 0.0), 0.0
    )
    active_force = np.where(agonist, active_force, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        needed = np.where(capacity > 0.0, active_force / capacity, np.inf)
    needed = np.where(agonist & (active_force > 0.0), needed, 0.0)
    clipped = np.clip(needed, 0.0, 1.0)
    unmade = np.where(agonist, active_force - clipped * capacity, 0.0)
    shortfall = muscles.arm * (unmade[..., LEFT] - unmade[..., RIGHT])
    return Activations(
        passive_torque,
        active_torque,
        needed,
        clipped,
        shortfall,
        fibre,
        velocity,
        typed,
        active_force,
    )


def stimulation_for(
    activation: np.ndarray, period: float, b: float = B_ACTIVATION, t_act: float = T_ACTIVATION
) -> np.ndarray:
    """The stimulation (unclipped) whose activation dynamics give the periodic
    ``activation`` (K, ...) sampled over one ``period`` s: u = (T a' + B a)/(1 - (1 - B) a),
    a' the periodic central difference."""
    k = activation.shape[0]
    h = period / k
    slope = (np.roll(activation, -1, axis=0) - np.roll(activation, 1, axis=0)) / (2.0 * h)
    return (t_act * slope + b * activation) / (1.0 - (1.0 - b) * activation)


# Cycles the marching runs before its stimulation is kept: the activations forget their
# start within a few deactivation times (T_act / B = 50 ms), a cycle is 1 s.
MARCH_CYCLES = 3
BISECTION_STEPS = 50
RELAX_TOLERANCE = 0.01  # of the muscle's full active force


@njit(cache=True)
def _step_force(u, a_s, a_f, h, slow, fast):
    # Both types' activations after h with u held, and the force they make at the step's end.
    u_s, u_f = recruitment_kernel(u)
    s_ = activation_step_exact_kernel(a_s, u_s, h, B_ACTIVATION, T_ACTIVATION)
    f_ = activation_step_exact_kernel(a_f, u_f, h, B_ACTIVATION, T_ACTIVATION_FAST)
    return s_ * slow + f_ * fast, s_, f_


@njit(cache=True)
def march_stimulation(target, slow, fast, h, cycles, bisections):
    """The stimulation (K, m) held over each step [t_k, t_k+1] of ``h`` s, marched through
    ``cycles`` repeats of the periodic ``target`` force (K, m) N from rest, whose slow and
    fast activations make the target at the step's end with capacities ``slow`` and
    ``fast`` (K, m) N (found in ``bisections`` halvings: the force grows with u), and
    each step's code: 0 reached, 1 too weak (u = 1), -1 could not relax (u = 0). The
    last cycle's."""
    k_n, m = target.shape
    u_out = np.zeros((k_n, m))
    code = np.zeros((k_n, m))
    for j in range(m):
        a_s = 0.0
        a_f = 0.0
        for c in range(cycles):
            for k in range(k_n):
                nxt = (k + 1) % k_n
                want, cs, cf = target[nxt, j], slow[nxt, j], fast[nxt, j]
                top, s1, f1 = _step_force(1.0, a_s, a_f, h, cs, cf)
                low, s0, f0 = _step_force(0.0, a_s, a_f, h, cs, cf)
                flag = 0.0
                if want >= top:
                    u, a_s, a_f = 1.0, s1, f1
                    flag = 1.0 if want > top else 0.0
                elif want <= low:
                    # An idle muscle's activation decays without ever reaching zero: only
                    # a residue above a hundredth of its strength counts as unrelaxed.
                    u, a_s, a_f = 0.0, s0, f0
                    flag = -1.0 if low - want > RELAX_TOLERANCE * (cs + cf) else 0.0
                else:
                    lo, hi = 0.0, 1.0
                    for _ in range(bisections):
                        mid = 0.5 * (lo + hi)
                        if _step_force(mid, a_s, a_f, h, cs, cf)[0] < want:
                            lo = mid
                        else:
                            hi = mid
                    u = 0.5 * (lo + hi)
                    _, a_s, a_f = _step_force(u, a_s, a_f, h, cs, cf)
                if c == cycles - 1:
                    u_out[k, j] = u
                    code[k, j] = flag
    return u_out, code


def fibre_stimulation(
    active_force: np.ndarray, capacity: np.ndarray, period: float
) -> tuple[np.ndarray, np.ndarray]:
    """The stimulation of muscles with slow and fast fibres (module docstring): for the
    needed ``active_force`` (K, n, 2) N and the types' ``capacity`` (2, K, n, 2) N over one
    cycle of ``period`` s, the stimulation held over each step whose two activations give
    the needed force at the step's end. Returns it at the samples (the mean of the steps
    around each, (K, n, 2)) and each step's reach: 0 reached, 1 too weak even at u = 1,
    -1 the activations could not fall fast enough even at u = 0."""
    k, n, _ = active_force.shape
    flat = (active_force.reshape(k, -1), capacity[0].reshape(k, -1), capacity[1].reshape(k, -1))
    u, code = march_stimulation(*flat, period / k, MARCH_CYCLES, BISECTION_STEPS)
    held = u.reshape(k, n, 2)
    return 0.5 * (held + np.roll(held, 1, axis=0)), code.reshape(k, n, 2)


@dataclass(frozen=True)
class Forward:
    """The engine driven by the inferred stimulation: its ``error`` against the target
    (the thesis' error over the swim's window), its joint ``amplitude`` (n,) rad beside
    the target's, whether it stayed finite."""

    error: float
    amplitude: np.ndarray
    ok: bool


@dataclass(frozen=True)
class Inverse:
    """The answer for one body, water, muscle model and parameter set; arrays over one
    cycle (K samples) and the actuated joints (n), sides last (left, right).

    ``needed_torque`` the motion takes; ``tissue_torque`` and ``passive_torque`` (the
    muscles' passive forces through the arm) the joint's own share; ``active_torque`` the
    rest, what the activations must make; ``activation_needed`` unbounded (> 1: too weak,
    inf: no force to give), ``activation`` clipped to [0, 1]; ``shortfall_torque`` what the
    clipped activations leave unmade (N*m); ``fibre_length`` (m, the unit's for a rigid
    muscle); ``stimulation_needed`` unbounded and
    ``stimulation`` clipped; ``timing`` the left muscles' timing over `TIMING_CYCLES`
    repeated cycles, ``pattern`` its check against the animal's; ``forward`` the check."""

    label: str
    robot: Robot
    params: MuscleParameters
    target: Target
    motion: NeededMotion
    muscles: JointMuscles
    tissue_torque: np.ndarray
    passive_torque: np.ndarray
    active_torque: np.ndarray
    activation_needed: np.ndarray
    activation: np.ndarray
    shortfall_torque: np.ndarray
    fibre_length: np.ndarray
    stimulation_needed: np.ndarray
    stimulation: np.ndarray
    timing: analysis.Timing
    pattern: PatternCheck
    forward: Forward | None

    @property
    def needed_torque(self) -> np.ndarray:
        return self.motion.torque

    @property
    def time(self) -> np.ndarray:
        return self.motion.time

    @property
    def infeasible_share(self) -> np.ndarray:
        """(n,) share of the cycle in which the needed activation exceeds 1."""
        return (self.activation_needed > 1.0).any(axis=-1).mean(axis=0)

    @property
    def passive_share(self) -> np.ndarray:
        """(n,) RMS of the passive torque over the RMS of the needed torque: how much of
        the work the pre-stretched muscles' passive forces do (or undo)."""
        rms = np.sqrt(np.mean(self.needed_torque**2, axis=0))
        return np.sqrt(np.mean(self.passive_torque**2, axis=0)) / np.where(rms > 0, rms, np.nan)

    def stimulation_emg(self) -> RecordedEMG:
        """The clipped stimulation as a periodic `RecordedEMG` (one cycle and its closing
        sample), to drive `simulate`."""
        time = np.append(self.time, 1.0 / self.motion.frequency)
        u = np.concatenate([self.stimulation, self.stimulation[:1]], axis=0)
        return RecordedEMG(time, u, source=f"inverse ({self.label})")

    def summary(self) -> dict:
        """JSON-ready figures of the answer (the report's tables and study.json hold these)."""
        j = analysis.json_ready
        return {
            "label": self.label,
            "needed_torque_amplitude_nm": j(0.5 * np.ptp(self.needed_torque, axis=0)),
            "active_torque_amplitude_nm": j(0.5 * np.ptp(self.active_torque, axis=0)),
            "passive_share": j(self.passive_share),
            "peak_activation_needed": j(self.activation_needed.max(axis=(0, 2))),
            "infeasible_share": j(self.infeasible_share),
            "largest_shortfall_nm": j(np.abs(self.shortfall_torque).max(axis=0)),
            "stimulation_clipped_share": j(
                ((self.stimulation_needed < 0) | (self.stimulation_needed > 1))
                .any(axis=-1)
                .mean(axis=0)
            ),
            "onset_after_longest_cycles": j(self.timing.onset_phase),
            "emg_wave_speed_bl_per_cycle": j(self.timing.emg_wave_speed_bl_per_cycle),
            "curvature_wave_speed_bl_per_cycle": j(self.timing.curvature_wave_speed_bl_per_cycle),
            "pattern": self.pattern.as_dict(),
            "forward": None
            if self.forward is None
            else {
                "error": j(self.forward.error),
                "amplitude_rad": j(self.forward.amplitude),
                "ok": self.forward.ok,
            },
        }


def _timing(
    robot: Robot, time: np.ndarray, period: float, length, stimulation, angle
) -> tuple[analysis.Timing, PatternCheck]:
    reps = TIMING_CYCLES
    t = np.concatenate([time + c * period for c in range(reps)])
    timing = analysis.activation_timing(
        t,
        np.tile(length, (reps, 1, 1)),
        np.tile(stimulation, (reps, 1, 1)),
        np.tile(angle, (reps, 1)),
        robot.joint_positions_bl,
        1.0 / period,
    )
    ratio = timing.emg_wave_speed_bl_per_cycle / timing.curvature_wave_speed_bl_per_cycle
    pattern = check_pattern(
        robot.joint_positions_bl, timing.onset_phase, timing.onset_lengthening_fraction, ratio
    )
    return timing, pattern


def invert(
    robot: Robot,
    params: MuscleParameters,
    target: Target,
    frequency: float = 1.0,
    water: Water | None = None,
    w: float | None = None,
    moment_arm_form: str = "thesis",
    dt: float | None = None,
    label: str = "",
    forward: bool = True,
    motion: NeededMotion | None = None,
) -> Inverse:
    """The stimulation set 0 of ``params`` needs for ``robot`` to swim ``target`` at
    ``frequency`` Hz in ``water`` (module docstring). ``motion`` reuses a `needed_motion`
    of the same body, target and water; ``forward`` swims the answer as a check."""
    params = params.select([0]) if params.n_sets > 1 else params
    target = target_for_robot(robot, target)
    if motion is None:
        motion = needed_motion(robot, target, frequency, water, dt)
    period = 1.0 / motion.frequency
    muscles = joint_muscles(robot, params, motion.angle, motion.rate, moment_arm_form)
    solved = static_optimisation(params, muscles, motion.torque - muscles.tissue, period, w)
    if params.has_fibre_types:
        stimulation, reach = fibre_stimulation(solved.active_force, solved.capacity, period)
        # Unreached steps read as outside [0, 1], as an unclipped inversion would.
        stimulation_needed = stimulation + reach
    else:
        stimulation_needed = stimulation_for(solved.clipped, period)
        stimulation = np.clip(stimulation_needed, 0.0, 1.0)
    timing, pattern = _timing(robot, motion.time, period, muscles.length, stimulation, motion.angle)
    answer = Inverse(
        label=label,
        robot=robot,
        params=params,
        target=target,
        motion=motion,
        muscles=muscles,
        tissue_torque=muscles.tissue,
        passive_torque=solved.passive_torque,
        active_torque=solved.active_torque,
        activation_needed=solved.needed,
        activation=solved.clipped,
        shortfall_torque=solved.shortfall,
        fibre_length=solved.fibre_length,
        stimulation_needed=stimulation_needed,
        stimulation=stimulation,
        timing=timing,
        pattern=pattern,
        forward=None,
    )
    if not forward:
        return answer
    return replace(answer, forward=swim_forward(answer, water, w, moment_arm_form, dt))


def swim_forward(
    answer: Inverse,
    water: Water | None = None,
    w: float | None = None,
    moment_arm_form: str = "thesis",
    dt: float | None = None,
) -> Forward:
    """The engine driven by ``answer``'s stimulation from rest, scored as a swim is."""
    unlagged = replace(answer.params, time_lag=np.zeros(1))
    traj = simulate(
        answer.robot,
        unlagged,
        answer.stimulation_emg(),
        FORWARD_DURATION,
        dt,
        water=water,
        w=w,
        moment_arm=moment_arm_form,
        record_muscles=False,
        energy_model=None,
    )
    f = answer.motion.frequency
    error = float(analysis.trajectory_error(traj, answer.target, FORWARD_TRANSIENT, f)[0])
    window = analysis.analysis_window(traj.time, f, FORWARD_TRANSIENT)
    angles = traj.actuated_angles[0, window]
    return Forward(error=error, amplitude=0.5 * np.ptp(angles, axis=0), ok=bool(traj.ok[0]))


def delvolve_timing(
    robot: Robot, params: MuscleParameters, motion: NeededMotion, emg_wave_speed: float = 1.0
) -> tuple[analysis.Timing, PatternCheck]:
    """The timing of the reconstructed (Delvolve) EMG the forward fits use, delayed by set
    0's time lag, against the muscle lengths of the imposed target: where the fits' EMG
    lies on the same kinematics as the inverse's answer."""
    emg = ReconstructedEMG.for_robot(robot, emg_wave_speed, frequency=motion.frequency)
    lag = float(params.time_lag[0])
    u = emg.at(motion.time - lag)
    muscles = joint_muscles(robot, params, motion.angle, motion.rate)
    return _timing(robot, motion.time, 1.0 / motion.frequency, muscles.length, u, motion.angle)


def _double_force(robot: Robot, params: MuscleParameters) -> MuscleParameters:
    return replace(params, f_max=2.0 * params.f_max)


def _unstretched(robot: Robot, params: MuscleParameters) -> MuscleParameters:
    # l_opt at the muscles' rest length: neither muscle pulls passively at a straight joint.
    rest = np.broadcast_to(robot.segment_lengths[: robot.n_joints], params.l_opt.shape)
    return replace(params, l_opt=rest.copy())


def _as_given(robot: Robot, params: MuscleParameters) -> MuscleParameters:
    return params


def _with_tendons(ratio: float):
    def change(robot: Robot, params: MuscleParameters) -> MuscleParameters:
        return replace(params, tendon_ratio=np.full(params.l_opt.shape, ratio))

    return change


def _with_fast_fibres(share: float):
    def change(robot: Robot, params: MuscleParameters) -> MuscleParameters:
        return replace(params, fast_fraction=np.full(params.l_opt.shape, share))

    return change


# The sweep (docs/timing.md, "The inverse"): the water coefficients docs/water-sensitivity.md
# found to move the swim most, at the ends of their plausible ranges (that page's table),
# the other moment arm, the two parameters the answer leans on, the muscles' strength and
# their pre-stretch, series tendons (the unit's l_opt kept) and fast fibres. Each entry:
# label, water options, moment arm, parameter change.
SWEEP = (
    ("C_n 1.2 (cylinder)", {"head_normal_drag": 1.2, "body_normal_drag": 1.2}, "thesis", _as_given),
    ("C_n 6.2 (Webots)", {"head_normal_drag": 6.2, "body_normal_drag": 6.2}, "thesis", _as_given),
    (
        "C_t 0.02 (skin friction)",
        {"head_tangential_drag": 0.02, "body_tangential_drag": 0.02},
        "thesis",
        _as_given,
    ),
    ("C_t 0.3", {"head_tangential_drag": 0.3, "body_tangential_drag": 0.3}, "thesis", _as_given),
    (
        "c_a 0.5",
        {"head_added_mass": 0.5, "body_added_mass": 0.5, "tail_added_mass": 0.5},
        "thesis",
        _as_given,
    ),
    (
        "c_a 1.5",
        {"head_added_mass": 1.5, "body_added_mass": 1.5, "tail_added_mass": 1.5},
        "thesis",
        _as_given,
    ),
    ("consistent moment arm", {}, "consistent", _as_given),
    ("F_max x 2", {}, "thesis", _double_force),
    ("l_opt at rest length (no pre-stretch)", {}, "thesis", _unstretched),
    ("tendon ratio 0.1", {}, "thesis", _with_tendons(0.1)),
    ("tendon ratio 1", {}, "thesis", _with_tendons(1.0)),
    ("fast fibres 0.3", {}, "thesis", _with_fast_fibres(0.3)),
    ("fast fibres 0.7", {}, "thesis", _with_fast_fibres(0.7)),
)


@dataclass(frozen=True)
class InverseStudy:
    """The inverse for one body and target: ``answers`` (the first is the baseline: the
    first parameter set in the default water with the thesis' arm; then the other sets,
    then the `SWEEP` on the first set), ``delvolve`` the timing of the EMG the forward fits
    use on the same kinematics, with the baseline set's lag."""

    answers: tuple[Inverse, ...]
    delvolve: analysis.Timing
    delvolve_pattern: PatternCheck
    sources: tuple[str, ...]

    @property
    def baseline(self) -> Inverse:
        return self.answers[0]

    @property
    def verdict(self) -> str:
        """One sentence per finding: the baseline's pattern, how many variants keep it,
        the forward check."""
        base = self.baseline
        p = base.pattern
        checks = [
            ("an EMG wave faster than the bending wave", p.emg_faster),
            ("rear onsets while the muscle lengthens", p.rear_lengthening),
            ("onsets earlier in the length cycle towards the tail", p.shifts_towards_tail),
            ("front onsets near the longest length", p.front_near_longest),
        ]
        has = [text for text, ok in checks if ok]
        lacks = [text for text, ok in checks if not ok]
        first = (
            f"The stimulation the body needs ({base.label}) "
            + ("reproduces the animal's pattern" if p.reproduces else "does not reproduce it")
            + (f": it has {', '.join(has)}" if has else "")
            + (f"; it lacks {', '.join(lacks)}" if lacks else "")
            + f" (EMG {base.timing.emg_wave_speed_bl_per_cycle:.2f} against bending "
            f"{base.timing.curvature_wave_speed_bl_per_cycle:.2f} BL per cycle, rear "
            f"lengthening share {p.rear_lengthening_share:.2f})."
        )
        kept = sum(a.pattern.reproduces for a in self.answers)
        rear = base.robot.joint_positions_bl > 0.5 * (
            base.robot.joint_positions_bl[0] + base.robot.joint_positions_bl[-1]
        )
        onsets = np.array([a.timing.onset_phase[rear] for a in self.answers])
        second = (
            f"{kept} of the {len(self.answers)} answers (parameter sets, waters, arms, "
            "strength, pre-stretch, tendons, fibre types) reproduce the pattern; over them "
            f"the rear half's needed onsets lie {np.nanmin(onsets):+.2f} to "
            f"{np.nanmax(onsets):+.2f} cycle after the longest length (the baseline's "
            f"{np.nanmin(onsets[0]):+.2f} to {np.nanmax(onsets[0]):+.2f})."
        )
        worst = float(base.infeasible_share.max())
        third = (
            f"The muscles of {base.label} cannot make the needed torque for up to "
            f"{100 * worst:.0f} % of the cycle at one joint (they would need activations up "
            f"to {base.activation_needed.max():.2f})."
            if worst > 0
            else f"The muscles of {base.label} can make the needed torque throughout."
        )
        forward = base.forward
        fourth = (
            ""
            if forward is None
            else f" Driven by the inferred stimulation, the engine swims the target with "
            f"error {forward.error:.3f}."
        )
        return f"{first} {second} {third}{fourth}"

    def metrics(self) -> dict:
        """``study.json`` (docs/formats.md)."""
        base = self.baseline
        return {
            "salamuscle_version": __version__,
            "verdict": self.verdict,
            "robot": base.robot.name,
            "parameter_sets": list(self.sources),
            "positions_bl": analysis.json_ready(base.robot.joint_positions_bl),
            "criterion": "least sum of squared activations (the antagonist at zero)",
            "delvolve": {
                "onset_after_longest_cycles": analysis.json_ready(self.delvolve.onset_phase),
                "emg_wave_speed_bl_per_cycle": analysis.json_ready(
                    self.delvolve.emg_wave_speed_bl_per_cycle
                ),
                "pattern": self.delvolve_pattern.as_dict(),
            },
            "answers": [a.summary() for a in self.answers],
        }


def run_inverse_study(
    robot: Robot,
    parameter_sets: list[tuple[str, MuscleParameters]],
    target: Target,
    frequency: float = 1.0,
    water: Water | None = None,
    moment_arm_form: str = "thesis",
    emg_wave_speed: float = 1.0,
    sweep: bool = True,
    progress=lambda text: None,
) -> InverseStudy:
    """The baseline (the first of ``parameter_sets``, named), each other set, and with
    ``sweep`` the `SWEEP` on the first set; ``progress`` hears one line per answer."""
    if not parameter_sets:
        raise InputError("the inverse study needs at least one parameter set.")
    water = Water() if water is None else water
    target = target_for_robot(robot, target)
    motion = needed_motion(robot, target, frequency, water)
    answers = []
    for name, params in parameter_sets:
        progress(f"inverse of {name}")
        answers.append(
            invert(robot, params, target, frequency, water, None, moment_arm_form, label=name,
                   motion=motion)
        )  # fmt: skip
    if sweep:
        first_name, first = parameter_sets[0]
        for label, options, arm, change in SWEEP:
            progress(f"inverse of {first_name}, {label}")
            changed = water.with_options(**options)
            answers.append(
                invert(robot, change(robot, first), target, frequency, changed, None, arm,
                       label=f"{first_name}, {label}", motion=None if options else motion)
            )  # fmt: skip
    delvolve, delvolve_pattern = delvolve_timing(
        robot, parameter_sets[0][1], motion, emg_wave_speed
    )
    return InverseStudy(
        tuple(answers), delvolve, delvolve_pattern, tuple(n for n, _ in parameter_sets)
    )


MARKER = "study.json"
NEEDED_TIMING = "needed_timing.csv"  # the baseline's onsets, for fit --timing-reference


def write_inverse_study(study: InverseStudy, out: Path, overwrite: bool = False) -> list[Path]:
    """Write ``out/report.html``, ``out/study.json`` and ``out/needed_timing.csv`` (the
    baseline's onsets as a timing reference) staged (an error leaves ``out`` as it was); a
    folder holding an earlier study is replaced only with ``overwrite``."""
    from salamuscle.report.inverse_page import write_inverse_page  # matplotlib, when asked

    def pages(folder: Path) -> list[Path]:
        base = study.baseline
        needed = write_reference(
            folder / NEEDED_TIMING,
            base.robot.joint_positions_bl,
            base.timing.onset_phase,
            f"salamuscle study inverse: the onsets {base.label} needs (left muscles, cycles "
            "after the longest length), the reference format of fit --timing-reference",
        )
        return [needed, *write_inverse_page(study, folder)]

    return write_study(out, study.metrics(), pages, overwrite, "an inverse study", MARKER)
