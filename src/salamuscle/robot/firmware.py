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

With a CPG for the stimulation the head broadcasts the drive and turning instead
(`salamuscle.robot.codec.Codec.drive_broadcast`), and step 1-2 are the module's two
oscillators (`salamuscle.robot.module_cpg.ModuleOscillators`), fed back its own stretch
and coupled to its neighbours' through their frames; the module sends its own every
``state_period_s`` (`state_due`).

Units: angles rad (> 0 bends the joint to the left), rates rad/s, torques N*m (> 0
increases the angle), times s, phases in cycles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.model.cpg import CPG
from salamuscle.model.emg import half_sine_burst_kernel
from salamuscle.model.muscle import V_MAX_PER_L_OPT
from salamuscle.robot import defaults
from salamuscle.robot.controller import check_modules_drive
from salamuscle.robot.drive import Drive, implicit_torque, low_pass_velocity, muscle_cycle
from salamuscle.robot.module_cpg import ModuleOscillators

RATE_HZ = 1000.0  # a module's loop: the firmware rate of a joint module (issue 23)
SILENCE_S = 0.1  # zero torque after this long without a broadcast
# The drive broadcasts an oscillator frame's sync tells apart (the DBC's 3 bits), and the
# oldest a stamped state may be when it comes (s): an older one counts from a broadcast
# 8 before.
SYNCS = 8
STAMP_AGE_S = 0.02


@dataclass
class ModuleOutput:
    """One tick of a module: its ``torque`` (N*m, the one it commands) and, per muscle
    (side 0 left, 1 right), ``stimulation``, ``activation``, ``length`` (m), shortening
    ``velocity`` (m/s), ``force`` (N) and metabolic ``energy_rate`` (W); ``state`` says what
    set the torque: ``"muscles"``, ``"silent"`` (no broadcast for `SILENCE_S`), ``"head"``
    (a torque command) or ``"idle"`` (no broadcast yet); ``oscillators`` (2, 2: side,
    (phase rad, amplitude)) the module's CPG oscillators (None without a CPG)."""

    torque: float
    stimulation: np.ndarray
    activation: np.ndarray
    length: np.ndarray
    velocity: np.ndarray
    force: np.ndarray
    energy_rate: np.ndarray
    state: str
    oscillators: np.ndarray | None = None


class ModuleFirmware:
    """Joint ``joint`` (0-based) of ``drive``'s robot computed in its module: the drive's
    parameters, stimulation pattern (or CPG), activation update and inertia, run at
    ``rate_hz``; with a CPG its oscillator frame goes out every ``state_period_s`` and
    takes ``frame_s`` on the bus (its bits at the bus's bit rate)."""

    def __init__(
        self,
        drive: Drive,
        joint: int,
        *,
        rate_hz: float = RATE_HZ,
        torque_limit_nm: float = defaults.TORQUE_LIMIT_NM,
        silence_s: float = SILENCE_S,
        velocity_filter_s: float = defaults.VELOCITY_FILTER_S,
        state_period_s: float = defaults.STATE_PERIOD_S,
        frame_s: float = 0.0,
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
        self.state_period = float(
            validation.positive("oscillator state period", state_period_s, " s")
        )
        self.frame_s = float(validation.at_least("oscillator frame time", frame_s, 0.0, " s"))
        stimulation = drive.stimulation
        if isinstance(stimulation, CPG):
            self.oscillators: ModuleOscillators | None = ModuleOscillators(
                stimulation, joint, self._rest[0], self._muscle[2][0], self._lag
            )
        else:
            self.oscillators = None
            onsets = stimulation.onset_cycles[joint]
            duty = float(stimulation.duty_cycles[joint])
            self._bursts = (stimulation.frequency, onsets, duty, stimulation.amplitude)
        self._heard: float | None = None  # local time of the last broadcast
        self._next_state: float | None = None  # local time of the next oscillator frame
        # How many drive broadcasts an oscillator frame's sync tells apart: the bus's
        # (`salamuscle.robot.codec.Codec.syncs`, which the emulator sets), 8 in the DBC.
        self.syncs = SYNCS
        self._syncs: dict[int, float] = {}  # drive broadcast seq % syncs -> local time
        self._sync: int | None = None  # the last one's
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
        phase, heard = self._phase, self._heard
        oscillators = self.oscillators
        if oscillators is not None:  # a copy warms up: the module's own state stays
            self.oscillators = ModuleOscillators(
                oscillators.cpg, self.joint, oscillators.rest, oscillators.r, self._lag
            )
            self.on_drive(0.0, oscillators.cpg.drive, oscillators.cpg.turning)
        else:  # as after a broadcast: the bursts' kernel is loaded too
            self.on_broadcast(0.0, 0.0)
        self.tick(0.0, 0.0)
        self.tick(self.period, 0.0)
        self.activation, self.activation_fast, self.fibre = saved
        self._phase, self._heard, self._angle, self.velocity = phase, heard, None, 0.0
        self.oscillators, self._override, self._next_state = oscillators, None, None
        self._syncs, self._sync = {}, None

    def on_broadcast(self, time: float, phase: float) -> None:
        """A stimulation broadcast came at local ``time`` (s) with ``phase`` (cycles): the
        muscles take over again from any torque command."""
        self._phase = (float(phase), float(time))
        self._heard = float(time)
        self._override = None

    def on_drive(self, time: float, drive: float, turning: float, sequence: int = 0) -> None:
        """Drive broadcast ``sequence`` came at local ``time`` (s) (with a CPG): the
        oscillators take its ``drive`` and ``turning`` (starting at the first), the muscles
        take over again from any torque command, and its time is kept: the clock every
        node's oscillator frames are stamped against (every node took it at the same
        instant)."""
        if self.oscillators is None:
            return
        self.oscillators.set_drive(drive, turning)
        self.oscillators.start(time)
        self._heard = float(time)
        self._override = None
        self._syncs[sequence % self.syncs] = float(time)
        self._sync = sequence % self.syncs

    def state_frame(self) -> tuple[tuple[float, float], tuple[float, float], int, float | None]:
        """What the module's oscillator frame carries now: phases (cycles) and amplitudes
        (left, right), the sync (the last drive broadcast's seq modulo ``syncs``) and the
        stamp, s from that broadcast to the oscillators' time (None before any)."""
        oscillators = self.oscillators
        phases, amplitudes = oscillators.frame_values()
        if self._sync is None:
            return phases, amplitudes, 0, None
        return phases, amplitudes, self._sync, oscillators.time - self._syncs[self._sync]

    def on_state(
        self,
        time: float,
        joint: int,
        phase_cycles,
        amplitude,
        sync: int = 0,
        stamp: float | None = None,
    ) -> None:
        """A module's oscillator frame came at local ``time`` (s): joint ``joint``'s phases
        (cycles) and amplitudes, kept if they couple into this module's oscillators. They
        held ``stamp`` s after drive broadcast ``sync`` came here too; without a stamp, or
        one that does not fit (a broadcast this module missed, or one of 8 before), they
        held ``frame_s`` before now (the frame's own time on the bus, its wait behind
        other frames unseen)."""
        if self.oscillators is None:
            return
        held = time - self.frame_s
        if stamp is not None and sync in self._syncs:
            stamped = self._syncs[sync] + stamp
            if 0.0 <= time - stamped <= STAMP_AGE_S:
                held = stamped
        self.oscillators.on_state(held, joint, phase_cycles, amplitude)

    def state_due(self, time: float) -> bool:
        """Whether the module sends its oscillators' frame at local ``time`` (s): every
        ``state_period_s`` once its CPG runs, joint j in the j-th of n_joints slots of the
        period, so that the modules' frames do not queue behind each other on the bus (a
        frame's wait would be a phase error the receiver cannot see); a yes counts as
        sent."""
        oscillators = self.oscillators
        if oscillators is None or oscillators.time is None:
            return False
        if self._next_state is None:
            slot = self.joint / self.drive.robot.n_joints
            self._next_state = oscillators.started + slot * self.state_period
        if time < self._next_state - 1e-9:
            return False
        while self._next_state <= time + 1e-9:
            self._next_state += self.state_period
        return True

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
        if self.oscillators is not None:
            self.oscillators.advance(time, angle, self.velocity, self.silence_s)
            started = self._heard is not None
            u = self.oscillators.stimulation()[None] if started else np.zeros((1, 2))
        else:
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
        if self._heard is None:
            state, value = "idle", 0.0
        elif time - self._heard > self.silence_s:
            state, value = "silent", 0.0
        if self._override is not None:
            state, value = "head", self._override
        if not math.isfinite(value):
            value = 0.0
        value = min(max(value, -self.torque_limit), self.torque_limit)
        oscillators = None if self.oscillators is None else self.oscillators.state[:2, :2].copy()
        return ModuleOutput(
            value, u[0], mixed, length[0], velocity[0], force[0], energy[0], state, oscillators
        )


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
