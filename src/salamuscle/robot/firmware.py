"""The muscles computed in a joint module (thesis 6.6): the reference a firmware port follows,
and what the emulated modules run.

In the modules architecture the head sends one frame a period, the stimulation's phase
(`salamuscle.robot.codec.Codec.stimulation_broadcast`); each module runs its own loop at its
own rate (``rate_hz``, 1 kHz by default), on its own clock:

1. the phase: the last broadcast's, advanced at the stimulation's frequency since it came
   (a lost broadcast costs nothing while the next one comes);
2. the stimulation of its two muscles: the reconstructed EMG's half-sine bursts of its
   joint at that phase, its set's time lag applied, as the engine drives them;
3. its angle from its encoder and its velocity, the difference of the last two readings
   over the tick, smoothed by the head's low-pass filter (``velocity_filter_s``);
4. activation, muscle forces and the joint torque with the head's kernels
   (`salamuscle.robot.drive.muscle_cycle`, the engine's inlined functions), held over the
   tick by the implicit law (`salamuscle.robot.drive.implicit_torque`);
5. safety in the module: the torque clamped to ``torque_limit_nm``; zero torque once no
   broadcast came for ``silence_s`` (the head stopped, or the bus broke); a torque command
   from the head overrides the muscles (the head's stops and exit zeros) until the next
   broadcast.

Units: angles rad (> 0 bends the joint to the left), rates rad/s, torques N*m (> 0
increases the angle), times s, phases in cycles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.model.emg import half_sine_burst_kernel
from salamuscle.model.muscle import V_MAX_PER_L_OPT
from salamuscle.robot import defaults
from salamuscle.robot.controller import check_modules_drive
from salamuscle.robot.drive import Drive, implicit_torque, low_pass_velocity, muscle_cycle

RATE_HZ = 1000.0  # a module's loop: the firmware rate of a joint module (issue 23)
SILENCE_S = 0.1  # zero torque after this long without a broadcast


@dataclass
class ModuleOutput:
    """One tick of a module: its ``torque`` (N*m, the one it commands) and, per muscle
    (side 0 left, 1 right), ``stimulation``, ``activation``, ``length`` (m), shortening
    ``velocity`` (m/s), ``force`` (N) and metabolic ``energy_rate`` (W); ``state`` says what
    set the torque: ``"muscles"``, ``"silent"`` (no broadcast for `SILENCE_S`), ``"head"``
    (a torque command) or ``"idle"`` (no broadcast yet)."""

    torque: float
    stimulation: np.ndarray
    activation: np.ndarray
    length: np.ndarray
    velocity: np.ndarray
    force: np.ndarray
    energy_rate: np.ndarray
    state: str


class ModuleFirmware:
    """Joint ``joint`` (0-based) of ``drive``'s robot computed in its module: the drive's
    parameters, stimulation pattern, activation update and inertia, run at ``rate_hz``."""

    def __init__(
        self,
        drive: Drive,
        joint: int,
        *,
        rate_hz: float = RATE_HZ,
        torque_limit_nm: float = defaults.TORQUE_LIMIT_NM,
        silence_s: float = SILENCE_S,
        velocity_filter_s: float = defaults.VELOCITY_FILTER_S,
    ) -> None:
        check_modules_drive(drive)
        na = drive.robot.n_joints
        if isinstance(joint, bool) or not isinstance(joint, int) or not 0 <= joint < na:
            raise InputError(f"joint must be 0..{na - 1}, got {joint!r}.")
        self.drive, self.joint = drive, joint
        self.period = 1.0 / float(validation.positive("module rate", rate_hz, " Hz"))
        self.torque_limit = float(validation.positive("torque limit", torque_limit_nm, " N*m"))
        self.silence_s = float(validation.positive("module silence", silence_s, " s"))
        self.velocity_filter_s = float(
            validation.at_least("velocity filter", velocity_filter_s, 0.0, " s")
        )
        p, j = drive.params, slice(joint, joint + 1)
        self._types = p.has_fibre_types
        self._fast = p.fast_fraction[0, j] if self._types else np.zeros(1)
        self._tendon = p.tendon_ratio[0, j]
        self._muscle = (p.f_max[0, j], p.l_opt[0, j], p.r[0, j])
        self._tissue = (p.tissue_stiffness[0, j], p.tissue_damping[0, j])
        self._rest = drive.robot.segment_lengths[j]
        self._inertia = drive.inertia[j]
        self._lag = float(p.time_lag[0])
        emg = drive.stimulation
        onsets, duty = emg.onset_cycles[joint], float(emg.duty_cycles[joint])
        self._bursts = (emg.frequency, onsets, duty, emg.amplitude)
        self.activation = np.zeros((1, 2))
        self.activation_fast = np.zeros((1, 2))
        self.fibre = np.full((1, 2), np.nan)
        self._phase: tuple[float, float] | None = None  # (phase, local time it came)
        self._override: float | None = None
        self._angle: float | None = None
        self.velocity = 0.0

    def warm_up(self) -> None:
        """Run one tick and forget it: its compiled code is loaded before the first real
        tick, which would otherwise take a while (a real-time emulator's thread)."""
        saved = (self.activation.copy(), self.activation_fast.copy(), self.fibre.copy())
        phase = self._phase
        self._phase = (0.0, 0.0)  # as after a broadcast: the bursts' kernel is loaded too
        self.tick(0.0, 0.0)
        self.activation, self.activation_fast, self.fibre = saved
        self._phase, self._angle, self.velocity = phase, None, 0.0

    def on_broadcast(self, time: float, phase: float) -> None:
        """A stimulation broadcast came at local ``time`` (s) with ``phase`` (cycles): the
        muscles take over again from any torque command."""
        self._phase = (float(phase), float(time))
        self._override = None

    def on_torque_command(self, torque: float) -> None:
        """The head commanded ``torque`` (N*m): held, clamped, until the next broadcast."""
        self._override = float(torque)

    def phase_at(self, time: float) -> float | None:
        """The stimulation phase (cycles) at local ``time``, from the last broadcast."""
        if self._phase is None:
            return None
        phase, since = self._phase
        return phase + self._bursts[0] * (time - since)

    def stimulation_at(self, time: float) -> np.ndarray:
        """The stimulation (2,) of the module's two muscles at local ``time`` (0 before any
        broadcast): the bursts at the phase's time, the set's lag applied."""
        phase = self.phase_at(time)
        if phase is None:
            return np.zeros(2)
        frequency, onsets, duty, amplitude = self._bursts
        t = (phase % 1.0) / frequency - self._lag
        return np.array([half_sine_burst_kernel(t, frequency, o, duty, amplitude) for o in onsets])

    def tick(self, time: float, angle: float) -> ModuleOutput:
        """One loop of the module at local ``time`` (s) with its encoder's ``angle`` (rad):
        the torque to command for the next tick, and what its muscles did."""
        angle = float(angle)
        if self._angle is not None and math.isfinite(angle):
            raw = (angle - self._angle) / self.period
            self.velocity = low_pass_velocity(
                self.velocity, raw, self.period, self.velocity_filter_s
            )
        self._angle = angle
        u = self.stimulation_at(time)[None]
        theta, theta_dot = np.array([angle]), np.array([self.velocity])
        f_max, l_opt, r = self._muscle
        torque, length, velocity, force, energy, damping, stiffness = muscle_cycle(
            self.activation,
            self.activation_fast,
            self.fibre,
            self._tendon,
            self._types,
            self._fast,
            u,
            self.period,
            self.drive.activation_update == "euler",
            theta,
            theta_dot,
            self._rest,
            f_max,
            l_opt,
            r,
            *self._tissue,
            self.drive.w,
            V_MAX_PER_L_OPT,
        )
        torque = implicit_torque(torque, damping, stiffness, theta_dot, self.period, self._inertia)
        fast = self._fast[0]
        mixed = (1.0 - fast) * self.activation[0] + fast * self.activation_fast[0]
        state = "muscles"
        value = float(torque[0])
        if self._phase is None:
            state, value = "idle", 0.0
        elif time - self._phase[1] > self.silence_s:
            state, value = "silent", 0.0
        if self._override is not None:
            state, value = "head", self._override
        if not math.isfinite(value):
            value = 0.0
        value = min(max(value, -self.torque_limit), self.torque_limit)
        return ModuleOutput(value, u[0], mixed, length[0], velocity[0], force[0], energy[0], state)


def module_firmware(
    drive: Drive, torque_limits: np.ndarray | None = None, **settings
) -> list[ModuleFirmware]:
    """One `ModuleFirmware` per actuated joint of ``drive``'s robot, in joint order, each
    clamped to its ``torque_limits`` (N*m, one per joint; default `defaults.TORQUE_LIMIT_NM`);
    ``settings`` go to every module."""
    na = drive.robot.n_joints
    limits = np.full(na, defaults.TORQUE_LIMIT_NM) if torque_limits is None else torque_limits
    return [
        ModuleFirmware(drive, j, torque_limit_nm=float(limits[j]), **settings) for j in range(na)
    ]
