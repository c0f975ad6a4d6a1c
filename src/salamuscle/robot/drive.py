"""What the head computes each cycle (thesis 5.1): stimulation -> activation -> muscle
forces -> joint torques, from the measured joint angles and the velocities derived from
them, with the project's own muscle and joint kernels (`salamuscle.model.muscle`,
`salamuscle.model.joint`: the very functions the engine inlines), or a PD position law, or the
muscles' passive forces alone.

Angles in rad (> 0 bends the joint to the left, `salamuscle.model.joint`), velocities in rad/s,
torques in N*m (> 0 increases the angle), times in s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.model.cpg import CPG, muscle_stretch, oscillator_rates
from salamuscle.model.emg import ReconstructedEMG, RecordedEMG
from salamuscle.model.energy import SLOW_FIBRE_FRACTION, UMBERGER_2010, metabolic_rate_kernel
from salamuscle.model.fibres import (
    FAST_SPEED_RATIO,
    T_ACTIVATION_FAST,
    recruitment_kernel,
)
from salamuscle.model.joint import (
    joint_torque_kernel,
    length_rate_kernel,
    muscle_lengths_kernel,
    rescaled_w,
)
from salamuscle.model.morphology import Robot
from salamuscle.model.muscle import (
    B_ACTIVATION,
    T_ACTIVATION,
    V_MAX_PER_L_OPT,
    activation_step_euler_kernel,
    activation_step_exact_kernel,
)
from salamuscle.model.parameters import MuscleParameters
from salamuscle.model.tendon import (
    balanced_fibre_kernel,
    passive_fibre_length_kernel,
    unit_lengths_kernel,
    unit_side_kernel,
)
from salamuscle.model.wave import JointWave
from salamuscle.robot import defaults

MODES = ("muscle", "pd", "passive")
ACTIVATION_UPDATES = ("exact", "euler")
# How the muscles' torque is held over a period (docs/robot.md, "The head's muscle law").
LAWS = ("implicit", "explicit")
EXPLICIT_LIMIT = 2.0  # c T / I above which an explicit damper held over T diverges
# The head integrates a CPG in Heun steps no longer than this (s), whatever its period.
CPG_STEP = 2e-3


def joint_inertia(robot: Robot, motor_armature: float = defaults.MOTOR_ARMATURE) -> np.ndarray:
    """Each actuated joint's inertia (kg*m^2) as the head's law sees it: the module behind
    the joint about the joint, m (L^2 + width^2)/12 + m (L/2)^2, plus the motor's armature.
    The chain and the water add to it, so the law errs on the side of damping."""
    armature = float(validation.at_least("motor armature", motor_armature, 0.0, " kg*m^2"))
    behind = robot.modules[1 : robot.n_joints + 1]
    return (
        np.array(
            [
                m.mass * (m.length**2 + m.width**2) / 12 + m.mass * (m.length / 2) ** 2
                for m in behind
            ]
        )
        + armature
    )


@dataclass(frozen=True)
class DriveOutput:
    """One cycle's result per actuated joint: ``torque`` (n,) N*m and, per muscle
    (n, 2; side 0 left, 1 right), its ``stimulation``, ``activation``, ``length`` (m),
    shortening ``velocity`` (m/s), ``force`` (N) and metabolic ``energy_rate`` (W, the
    engine's default model, Umberger 2010 clamped); muscle quantities are zero in the PD
    mode."""

    torque: np.ndarray
    stimulation: np.ndarray
    activation: np.ndarray
    length: np.ndarray
    velocity: np.ndarray
    force: np.ndarray
    energy_rate: np.ndarray


class Drive:
    """The head's joint law for ``robot``: ``mode`` ``"muscle"`` (two Hill muscles per joint
    with one set of ``params``, driven by ``stimulation`` delayed by the set's time lag, as
    the engine does), ``"passive"`` (the same muscles never stimulated: "touch the robot and
    feel the muscles") or ``"pd"`` (kp, kd = ``pd_gains`` N*m/rad, N*m*s/rad tracking
    ``wave``). ``activation`` ``"exact"`` (the closed-form update, stable at any period) or
    ``"euler"`` (explicit, unstable above 2 T_act/(B + (1 - B) u), the thesis' fig 5.1).
    ``law`` ``"implicit"`` holds the muscles' torque over the period as the engine's
    linearly implicit step would for a joint of inertia ``inertia`` (n,) kg*m^2 (default
    `joint_inertia` with the modules' armature), stable at any c T / I; ``"explicit"`` is
    the thesis' torque at the measured state, unstable once c T / I exceeds 2. The PD law
    is always explicit (its gains are the motors')."""

    def __init__(
        self,
        robot: Robot,
        mode: str = "muscle",
        params: MuscleParameters | None = None,
        stimulation: ReconstructedEMG | RecordedEMG | CPG | None = None,
        *,
        wave: JointWave | None = None,
        pd_gains: tuple[float, float] = (2.0, 0.05),
        activation: str = "exact",
        w: float | None = None,
        law: str = "implicit",
        inertia: np.ndarray | None = None,
    ) -> None:
        if law not in LAWS:
            raise InputError(f"the head's law must be one of {', '.join(LAWS)}, got {law!r}.")
        if mode not in MODES:
            raise InputError(f"mode must be one of {', '.join(MODES)}, got {mode!r}.")
        if activation not in ACTIVATION_UPDATES:
            raise InputError(f"activation must be 'exact' or 'euler', got {activation!r}.")
        na = robot.n_joints
        params = MuscleParameters.uniform(na) if params is None else params
        if params.n_sets != 1 or params.n_joints != na:
            raise InputError(
                f"the robot's head takes one parameter set for {na} joints, got "
                f"{params.n_sets} for {params.n_joints}."
            )
        if mode == "muscle":
            stimulation = ReconstructedEMG.for_robot(robot) if stimulation is None else stimulation
            if stimulation.n_joints != na:
                raise InputError(
                    f"the stimulation has {stimulation.n_joints} joints, the robot {na}."
                )
        if mode == "pd":
            if wave is None:
                raise InputError("the PD mode needs a joint wave to track (wave=JointWave(...)).")
            if wave.n_joints != na:
                raise InputError(f"the joint wave has {wave.n_joints} joints, the robot {na}.")
        self.robot = robot
        self.mode = mode
        self.params = params
        self.stimulation = stimulation if mode == "muscle" else None
        self.wave = wave
        self.kp, self.kd = (
            float(validation.at_least(name, g, 0.0))
            for name, g in zip(("PD stiffness", "PD damping"), pd_gains, strict=True)
        )
        self.activation_update = activation
        self.w = rescaled_w() if w is None else float(validation.positive("w", w))
        self.activation = np.zeros((na, 2))  # the slow fibres' with two fibre types
        self.activation_fast = np.zeros((na, 2))  # the fast fibres' (zero with one type)
        # The fibres' lengths (m) of muscle-tendon units, a state of their own; NaN until
        # the first cycle sets them at their passive balance (unused for rigid tendons).
        self.fibre = np.full((na, 2), np.nan)
        self.law = law
        self.inertia = (
            joint_inertia(robot)
            if inertia is None
            else validation.positive("joint inertia", np.broadcast_to(inertia, (na,)), " kg*m^2")
        )
        # The largest c T / I the muscles' damping reached so far, and at which joint: what
        # an explicit law's stability hangs on (the emulated run reports it).
        self.largest_damping_ratio = (0.0, 0)
        self.cpg = HeadCPG(stimulation, robot, params) if isinstance(stimulation, CPG) else None

    def warm_up(self) -> None:
        """Run the cycle's computation once and forget it: its compiled code is loaded
        before the first real cycle, which would otherwise take tens of ms."""
        saved = self.activation.copy(), self.activation_fast.copy(), self.fibre.copy()
        cpg_saved = None if self.cpg is None else self.cpg.saved()
        zeros = np.zeros(self.robot.n_joints)
        self.step(0.0, 1e-3, zeros, zeros)
        self.activation, self.activation_fast, self.fibre = saved
        if self.cpg is not None:
            self.cpg.restore(cpg_saved)

    def stimulation_at(self, time: float) -> np.ndarray:
        """The stimulation (n, 2) at ``time`` (s) of the run, the set's time lag applied:
        u(t - time_lag), as the engine applies it."""
        na = self.robot.n_joints
        if self.stimulation is None:
            return np.zeros((na, 2))
        if self.cpg is not None:
            return self.cpg.stimulation()
        t = np.array([time - float(self.params.time_lag[0])])
        if isinstance(self.stimulation, RecordedEMG):
            return self.stimulation.at(self.stimulation.time[0] + t, periodic=True)[0]
        return self.stimulation.at(t)[0]

    def max_stimulation(self) -> float:
        """The largest stimulation the drive will give (for the Euler stability check)."""
        if self.stimulation is None:
            return 0.0
        if isinstance(self.stimulation, RecordedEMG):
            return float(self.stimulation.u.max())
        if isinstance(self.stimulation, CPG):
            return 1.0  # its bursts are clipped to 1
        return float(self.stimulation.amplitude)

    def step(self, time: float, dt: float, theta: np.ndarray, theta_dot: np.ndarray) -> DriveOutput:
        """The torques for the cycle at ``time`` (s) that lasts ``dt`` (s), from the joint
        angles ``theta`` and velocities ``theta_dot`` (n,): the activation advances over
        ``dt`` with the stimulation at ``time`` held, then the muscles' forces at the
        measured state give the torque."""
        na = self.robot.n_joints
        theta = np.asarray(theta, dtype=float)
        theta_dot = np.asarray(theta_dot, dtype=float)
        zeros = np.zeros((na, 2))
        if self.mode == "pd":
            target, rate = self.wave.angles_and_rates(time)
            torque = self.kp * (target[0] - theta) + self.kd * (rate[0] - theta_dot)
            return DriveOutput(torque, zeros, zeros, zeros, zeros, zeros, zeros)
        if self.cpg is not None and self.mode == "muscle":
            self.cpg.advance(time, theta, theta_dot)
        u = self.stimulation_at(time) if self.mode == "muscle" else zeros
        p = self.params
        types = p.has_fibre_types
        fast = p.fast_fraction[0] if types else np.zeros(na)
        torque, lengths, velocity, force, energy, damping, stiffness = muscle_cycle(
            self.activation,
            self.activation_fast,
            self.fibre,
            p.tendon_ratio[0],
            types,
            fast,
            u,
            dt,
            self.activation_update == "euler",
            theta,
            theta_dot,
            self.robot.segment_lengths,
            p.f_max[0],
            p.l_opt[0],
            p.r[0],
            p.tissue_stiffness[0],
            p.tissue_damping[0],
            self.w,
            V_MAX_PER_L_OPT,
        )
        ratio = damping * dt / self.inertia
        worst = int(np.argmax(ratio))
        if ratio[worst] > self.largest_damping_ratio[0]:
            self.largest_damping_ratio = (float(ratio[worst]), worst)
        if self.law == "implicit":
            torque = implicit_torque(torque, damping, stiffness, theta_dot, dt, self.inertia)
        # With two fibre types the log keeps the force-weighted activation, as the engine
        # records it.
        mixed = (1.0 - fast)[:, None] * self.activation + fast[:, None] * self.activation_fast
        return DriveOutput(torque, u, mixed, lengths, velocity, force, energy)


class HeadCPG:
    """A CPG (`salamuscle.model.cpg`) run by the head: its oscillators advanced to each
    cycle's time by Heun steps of at most `CPG_STEP`, the stretch of the joint angles
    measured that cycle held over them (the engine's stretch is the body's own state, one
    step behind at most); the bursts delayed by the set's time lag as a phase, 2 pi nu lag,
    as the engine delays them. The same rates (`oscillator_rates`) as `integrate`, and the
    same scalar laws as the engine's lanes."""

    def __init__(self, cpg: CPG, robot: Robot, params: MuscleParameters) -> None:
        if cpg.n_joints != robot.n_joints:
            raise InputError(f"the CPG has {cpg.n_joints} joints, the robot {robot.n_joints}.")
        self.cpg = cpg
        self.pairs, self.values = cpg.edges()
        self.nodes = cpg.node_table()
        self.state = cpg.initial_state()
        self.time = 0.0
        self.rest = robot.segment_lengths
        self.r = params.r[0]
        self.offset = self.nodes[:, 0] * float(params.time_lag[0])
        self._f = np.empty_like(self.state)
        self._g = np.empty_like(self.state)
        # (time, phase and amplitude (N, 2)) after each cycle's advance: the run's record.
        self.history: list[tuple[float, np.ndarray]] = []

    def saved(self) -> tuple[np.ndarray, float, int]:
        return self.state.copy(), self.time, len(self.history)

    def restore(self, saved: tuple[np.ndarray, float, int]) -> None:
        self.state, self.time = saved[0].copy(), saved[1]
        del self.history[saved[2] :]

    def advance(self, time: float, theta: np.ndarray, theta_dot: np.ndarray) -> None:
        """The oscillators from their last time to ``time`` (s), with the sensed stretch of
        the joint angles ``theta`` (rad) and rates ``theta_dot`` (rad/s); a time earlier
        than the last one restarts them."""
        if time < self.time:
            self.state, self.time = self.cpg.initial_state(), 0.0
            self.history.clear()
        span = time - self.time
        if span <= 0.0:
            self.history.append((time, self.state[:, :2].copy()))
            return
        xi = muscle_stretch(
            np.clip(theta, -3.0, 3.0), self.rest, self.r, theta_dot, self.cpg.feedback_lead
        )
        steps = max(1, math.ceil(span / CPG_STEP - 1e-9))
        h = span / steps
        a = self.cpg.convergence
        for _ in range(steps):
            oscillator_rates(self.state, self.pairs, self.values, self.nodes, xi, a, self._f)
            predicted = self.state + h * self._f
            oscillator_rates(predicted, self.pairs, self.values, self.nodes, xi, a, self._g)
            self.state = self.state + 0.5 * h * (self._f + self._g)
        self.time = time
        self.history.append((time, self.state[:, :2].copy()))

    def stimulation(self) -> np.ndarray:
        """The bursts (n, 2) of the oscillators' current state."""
        n = self.cpg.n_oscillators
        theta = self.state[:, 0] - self.offset
        return self.cpg.stimulation(theta.reshape(1, n), self.state[:, 1].reshape(1, n))[0]


def low_pass_velocity(velocity: float, raw: float, elapsed: float, tau: float) -> float:
    """The joint velocity (rad/s) after one reading: the finite difference ``raw`` over
    ``elapsed`` s blended into the last ``velocity`` by a first-order low-pass filter of
    time constant ``tau`` (s; 0: the raw difference), the head's and the modules' one
    filter."""
    alpha = 1.0 if tau == 0 else elapsed / (tau + elapsed)
    return velocity + alpha * (raw - velocity)


def implicit_torque(
    torque: np.ndarray,
    damping: np.ndarray,
    stiffness: np.ndarray,
    theta_dot: np.ndarray,
    period: float,
    inertia: np.ndarray,
) -> np.ndarray:
    """The torque (N*m) to hold over ``period`` (s): the linearly implicit Euler step of a
    joint of ``inertia`` (kg*m^2) whose law gives ``torque`` at the measured state, with
    ``damping`` c (N*m*s/rad) and ``stiffness`` k (N*m/rad, only a positive one) taken at
    the period's end: tau* = (tau - k T theta') / (1 + (c T + k T^2) / I), which for
    tau = -c theta' is the backward Euler damper, stable at any c T / I."""
    k = np.maximum(stiffness, 0.0)
    return (torque - k * period * theta_dot) / (1.0 + (damping * period + k * period**2) / inertia)


@njit(cache=True)
def muscle_cycle(
    activation,
    activation_fast,
    fibre,
    tendon_ratio,
    types,
    fast,
    u,
    dt,
    euler,
    theta,
    theta_dot,
    d,
    f_max,
    l_opt,
    r,
    k_tissue,
    c_tissue,
    w,
    v_rel,
):
    """Advance ``activation`` (n, 2) in place over ``dt`` with ``u`` held (with fibre
    ``types``, the slow fibres' and ``activation_fast`` the fast ones', their shares
    1 - ``fast`` : ``fast``, recruited by `salamuscle.model.fibres`), then the two
    muscles' lengths, velocities, forces and metabolic rates and the joint torque (the
    muscles' and the parallel tissue's, ``k_tissue`` N*m/rad and ``c_tissue`` N*m*s/rad) at
    each joint's measured state, with the engine's kernels. A muscle more than fully active
    (explicit Euler past its stability limit) acts as fully active: its force uses the
    activation clipped to [0, 1]."""
    n = theta.size
    torque = np.empty(n)
    lengths = np.empty((n, 2))
    velocity = np.empty((n, 2))
    force = np.empty((n, 2))
    energy = np.empty((n, 2))
    damping = np.empty(n)
    stiffness = np.empty(n)
    for j in range(n):
        tan_half = math.tan(0.5 * theta[j])
        l_left, l_right = muscle_lengths_kernel(tan_half, d[j], r[j])
        rate = length_rate_kernel(tan_half, r[j])
        v_left = rate * theta_dot[j]
        lengths[j, 0], lengths[j, 1] = l_left, l_right
        velocity[j, 0], velocity[j, 1] = v_left, -v_left
        damping[j] = c_tissue[j]
        stiffness[j] = k_tissue[j]
        for s in range(2):
            u_slow, u_fast = recruitment_kernel(u[j, s]) if types else (u[j, s], 0.0)
            a = activation[j, s]
            a_f = activation_fast[j, s]
            if euler:
                a = activation_step_euler_kernel(a, u_slow, dt, B_ACTIVATION, T_ACTIVATION)
                a_f = activation_step_euler_kernel(a_f, u_fast, dt, B_ACTIVATION, T_ACTIVATION_FAST)
            else:
                a = activation_step_exact_kernel(a, u_slow, dt, B_ACTIVATION, T_ACTIVATION)
                a_f = activation_step_exact_kernel(a_f, u_fast, dt, B_ACTIVATION, T_ACTIVATION_FAST)
            activation[j, s] = a
            activation_fast[j, s] = a_f
            a = min(max(a, 0.0), 1.0)
            a_f = min(max(a_f, 0.0), 1.0)
            l_mtu, v_mtu = lengths[j, s], velocity[j, s]
            l_fo, l_slack = unit_lengths_kernel(l_opt[j], tendon_ratio[j])
            l, v = l_mtu, v_mtu
            if l_slack > 0.0:
                # The fibre balances its tendon at the measured unit length, a backward
                # Euler step over the period from its last length (as the engine's fibre
                # follows the joint's new state).
                last = fibre[j, s]
                if not last == last:  # NaN: the first cycle starts at the passive balance
                    last = passive_fibre_length_kernel(l_mtu, l_fo, l_slack, w)
                l = balanced_fibre_kernel(
                    types, a, a_f, fast[j], l_mtu, last, last, dt, f_max[j], l_fo, l_slack,
                    w, v_rel,
                )  # fmt: skip
                v = (last - l) / dt
                fibre[j, s] = l
                lengths[j, s], velocity[j, s] = l, v
            unit_force, f_ce, _, dfdl, c_unit, _, _ = unit_side_kernel(
                types, a, a_f, fast[j], l_mtu, v_mtu, v_mtu, l, v, v, l, dt, f_max[j], l_fo,
                l_slack, w, v_rel,
            )  # fmt: skip
            f_pe = unit_force - f_ce
            force[j, s] = unit_force
            # dl/dtheta = -rate on the left, +rate on the right, dv/dtheta' likewise; the
            # torque is r/2 (F_left - F_right), so both sides add r/2 rate dF/dl and the
            # damping r/2 rate c (c = -dF/dv of a rigid muscle; a unit's fibre damping is in
            # its series slope, as in the engine).
            stiffness[j] += 0.5 * r[j] * rate * dfdl
            damping[j] += 0.5 * r[j] * rate * c_unit
            # As the engine charges two fibre types: the muscle's own slow share, the fast
            # fibres' v_max and the force-weighted activation.
            energy[j, s] = metabolic_rate_kernel(
                UMBERGER_2010,
                u[j, s],
                (1.0 - fast[j]) * a + fast[j] * a_f if types else a,
                l,
                v,
                f_ce,
                f_ce + f_pe,
                f_max[j],
                l_fo,
                w,
                FAST_SPEED_RATIO * v_rel if types else v_rel,
                1.0 - fast[j] if types else SLOW_FIBRE_FRACTION,
                True,
            )[3]
        torque[j] = joint_torque_kernel(force[j, 0], force[j, 1], r[j])
        torque[j] -= k_tissue[j] * theta[j] + c_tissue[j] * theta_dot[j]
    return torque, lengths, velocity, force, energy, damping, stiffness
