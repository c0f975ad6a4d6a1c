"""The head's real-time loop (thesis 5.1, 5.3): every period, read every joint's angle,
derive the joint velocities, compute the torques (`salamuscle.robot.drive`), check them
(`salamuscle.robot.safety`) and send them, timing each phase.

Reading: one broadcast position request answered by every module with its id in ``sdn``
(thesis 5.3.4, the default), or a request per module in turn (``read="poll"``), optionally
also for speed and torque (the first firmware's loop). Every position request carries the
cycle's number (modulo the codec's `sequences`) and a reply counts only if it echoes it: a
reply that comes after its cycle's read deadline is counted (``stale_replies``) and
dropped, never read as the next cycle's angle. Replies are gathered until all have come or
the read deadline. A joint's velocity is the difference of its last two angles over the
time between their arrivals (the link's `arrival` stamps, not when the head got round to
decoding them), smoothed by a first-order low-pass filter of time constant
``velocity_filter_s`` (0: none): encoder noise over a 2 ms difference is large.

Writing: a torque command per module, each waiting for its acknowledge when ``ack`` is on,
with ``torque_pause_s`` between frames (thesis 5.3.5). Zero torques go to every module on
every way out of `Controller.run`: the end of the run, a stop of the watchdog, Ctrl-C and
any exception. Each module's zero is tried on its own, whatever happened to the others: a
send that fails on a bus error is retried for up to ``ZERO_RETRY_S``, and the zero asks
for an acknowledge and is sent again until acknowledged, ``ZERO_TRIES`` times at most; the
modules that never acknowledged are named in the run's summary.

`check_setup` refuses, before any bus is opened, a configuration that does not fit the
robot and the loop.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import can
import numpy as np

from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.model.cpg import CPG
from salamuscle.model.emg import ReconstructedEMG
from salamuscle.model.muscle import euler_stability_limit
from salamuscle.robot import defaults
from salamuscle.robot.codec import Codec
from salamuscle.robot.config import RobotConfig
from salamuscle.robot.drive import Drive, DriveOutput, low_pass_velocity
from salamuscle.robot.link import Link
from salamuscle.robot.module_cpg import check_neighbour_couplings
from salamuscle.robot.protocol import LAYOUTS, signal_range
from salamuscle.robot.safety import SafetySettings, Watchdog, clamp_torques, guard_angles

READ_MODES = ("broadcast", "poll")
# Where the muscles are computed: in the head, which sends every module its torque, or in
# the modules, to which the head sends the stimulation's phase (`salamuscle.robot.firmware`).
ARCHITECTURES = ("head", "modules")
# The exit zeros: how long one module's zero is retried through bus errors (s), and how
# often it is sent before its acknowledge is given up on.
ZERO_RETRY_S = 0.05
ZERO_TRIES = 3
# Errors of a send that a later send may not meet: python-can's (socketcan's ENOBUFS is a
# can.CanOperationError) and the operating system's.
BUS_ERRORS = (can.CanError, OSError)


def check_modules_drive(drive: Drive) -> None:
    """Refuse, in one sentence, a ``drive`` the modules architecture cannot run: only the
    reconstructed EMG's bursts follow the broadcast phase, and only a CPG coupled between
    neighbours runs over the bus."""
    if drive.mode != "muscle" or not isinstance(drive.stimulation, ReconstructedEMG | CPG):
        raise InputError(
            "the modules architecture computes muscles driven by the reconstructed EMG "
            "(its bursts follow the broadcast phase) or by a CPG (its oscillators run in the "
            "modules); a recorded EMG, the PD and the passive modes run --architecture head."
        )
    if isinstance(drive.stimulation, CPG):
        check_neighbour_couplings(drive.stimulation)


def check_setup(
    config: RobotConfig, n_joints: int, settings: LoopSettings, drive: Drive | None = None
) -> None:
    """Refuse, in one sentence, a configuration whose modules are not one per actuated joint
    of a robot of ``n_joints``, whose torque frame cannot carry the loop's torque limit, or
    whose DBC lacks the stimulation broadcast the modules architecture sends; and, in the
    modules architecture, a ``drive`` whose muscles a phase cannot drive (only the
    reconstructed EMG's bursts follow one)."""
    if settings.architecture == "modules" and drive is not None:
        check_modules_drive(drive)
    if len(config.module_ids) != n_joints:
        raise InputError(
            f"the configuration names {len(config.module_ids)} modules, the robot has "
            f"{n_joints} actuated joints: give one module id per joint."
        )
    database = config.protocol.database
    names = {m.name for m in database.messages}
    if settings.architecture == "modules":
        cpg = drive is not None and isinstance(drive.stimulation, CPG)
        kinds = ("drive_broadcast", "oscillator_state") if cpg else ("stimulation_broadcast",)
        for kind in kinds:
            message = LAYOUTS[kind].message
            if message not in names:
                raise InputError(
                    f"the DBC {config.protocol.dbc} has no message {message!r}, which the "
                    f"modules architecture{' with a CPG' if cpg else ''} sends: add it "
                    "(docs/robot-protocol.md) or run --architecture head."
                )
    layout = LAYOUTS["torque_command"]
    message = database.get_message_by_name(layout.message)
    low, high = signal_range(message.get_signal_by_name(layout.value))
    scale = getattr(config.protocol, layout.scale)
    carried = min(-low, high) / scale
    limit = float(settings.safety.limits(n_joints).max())
    if carried < limit:
        raise InputError(
            f"{layout.scale} = {scale:g} lets a {layout.message} carry at most "
            f"{carried:.4g} N*m ({min(-low, high):g} counts), below the torque limit of "
            f"{limit:g} N*m: lower the scale or the limit."
        )


@dataclass(frozen=True)
class LoopSettings:
    """The loop: ``period_s``; ``duration_s`` of the run (None: until stopped); ``read``
    ``"broadcast"`` or ``"poll"``, with ``read_speed_torque`` (poll only) also asking each
    module for its speed and torque; ``read_timeout_s``, how long replies are awaited
    after a request (default: 80 % of the period); ``ack`` on the torque commands,
    awaited up to ``ack_timeout_s``; ``torque_pause_s`` between torque frames;
    ``velocity_filter_s`` the velocity filter's time constant; ``safety``;
    ``architecture`` ``"head"`` (the head computes the muscles and commands every torque)
    or ``"modules"`` (the head sends the stimulation's phase, or a CPG's drive and turning,
    once a period and supervises:
    it reads the angles, stops a joint past its guard with a torque command and zeroes
    every module on the way out; the modules compute their muscles,
    `salamuscle.robot.firmware`)."""

    period_s: float = defaults.PERIOD_S
    duration_s: float | None = 10.0
    read: str = "broadcast"
    read_speed_torque: bool = False
    read_timeout_s: float | None = None
    ack: bool = False
    ack_timeout_s: float = 2e-3
    torque_pause_s: float = 1e-4
    velocity_filter_s: float = defaults.VELOCITY_FILTER_S
    safety: SafetySettings = field(default_factory=SafetySettings)
    architecture: str = "head"

    def __post_init__(self) -> None:
        validation.positive("period", self.period_s, " s")
        if self.architecture not in ARCHITECTURES:
            raise InputError(
                f"architecture must be 'head' or 'modules', got {self.architecture!r}."
            )
        if self.duration_s is not None:
            validation.positive("duration", self.duration_s, " s")
        if self.read not in READ_MODES:
            raise InputError(f"read must be 'broadcast' or 'poll', got {self.read!r}.")
        if self.read_speed_torque and self.read != "poll":
            raise InputError("reading speed and torque needs read='poll' (a module at a time).")
        if self.read_timeout_s is not None:
            validation.positive("read timeout", self.read_timeout_s, " s")
        validation.positive("ack timeout", self.ack_timeout_s, " s")
        validation.at_least("torque pause", self.torque_pause_s, 0.0, " s")
        validation.at_least("velocity filter", self.velocity_filter_s, 0.0, " s")

    @property
    def read_deadline_s(self) -> float:
        return 0.8 * self.period_s if self.read_timeout_s is None else self.read_timeout_s


@dataclass(frozen=True)
class RunSummary:
    """How a run went: ``cycles`` done, the ``stop_reason`` (None: it ran its duration),
    ``warnings`` given at its start, frames the codec rejected by reason, the cycle log
    (`salamuscle.robot.cyclelog.CycleLog`), the modules whose exit zero was never
    acknowledged (``unconfirmed_zeros``, their ids: they may still hold a torque), and how
    many position replies came for an earlier cycle and were dropped (``stale_replies``)."""

    cycles: int
    stop_reason: str | None
    warnings: list[str]
    rejected: dict[str, int]
    log: object
    unconfirmed_zeros: tuple[int, ...] = ()
    stale_replies: int = 0


class Controller:
    """The loop of ``settings`` over ``link``, for the modules of ``codec`` (joint j is
    driven by ``codec.module_ids[j]``), computing with ``drive``; every cycle goes into
    ``log`` (a `CycleLog`). ``notify`` is told, in a sentence, when a module falls silent
    and when it answers again."""

    def __init__(
        self,
        link: Link,
        codec: Codec,
        drive: Drive,
        settings: LoopSettings,
        log,
        notify: Callable[[str], None] = lambda line: None,
    ) -> None:
        na = drive.robot.n_joints
        check_setup(codec.config, na, settings, drive)
        self.link, self.codec, self.drive = link, codec, drive
        self.notify = notify
        self.settings, self.log = settings, log
        self.limits = settings.safety.limits(na)
        self.index = {ident: j for j, ident in enumerate(codec.module_ids)}
        self.watchdog = Watchdog(na, settings.safety)
        self.angle = np.zeros(na)
        self.velocity = np.zeros(na)
        self._seen_at = np.full(na, np.nan)
        self._silent = np.zeros(na, dtype=bool)
        self._sequence = 0  # this cycle's number, modulo codec.sequences
        self.stale_replies = 0

    def warnings(self) -> list[str]:
        """What is wrong with the settings but not forbidden: an explicit Euler activation
        in the head at a period beyond its stability limit."""
        notes = []
        # In the modules architecture the activation steps at the modules' 1 ms, not here.
        head_computes = self.settings.architecture == "head"
        if (
            head_computes
            and self.drive.mode == "muscle"
            and self.drive.activation_update == "euler"
        ):
            limit = euler_stability_limit(self.drive.max_stimulation())
            if self.settings.period_s > limit:
                notes.append(
                    f"explicit Euler activation is unstable at a period of "
                    f"{self.settings.period_s * 1e3:g} ms: above {limit * 1e3:.1f} ms at the "
                    f"stimulation's peak (thesis fig 5.1); use the exact update."
                )
        return notes

    def run(self, should_stop: Callable[[], bool] = lambda: False) -> RunSummary:
        """Run the loop until its duration, a watchdog stop or ``should_stop()``; torques go
        to zero on every way out (Ctrl-C included, which is then raised again)."""
        s = self.settings
        cycles, reason = 0, None
        self.drive.warm_up()
        start = self.link.now()
        try:
            while s.duration_s is None or self.link.now() - start < s.duration_s - 1e-12:
                if should_stop():
                    reason = "stopped"
                    break
                reason = self._cycle(cycles, start)
                cycles += 1
                if reason is not None:
                    break
        finally:
            unconfirmed = self._zero_torques()
        return RunSummary(
            cycles,
            reason,
            self.warnings(),
            dict(self.codec.rejected),
            self.log,
            unconfirmed,
            self.stale_replies,
        )

    def _cycle(self, k: int, start: float) -> str | None:
        s, link = self.settings, self.link
        t0 = link.now()
        answered = self._read()
        t1 = link.now()
        began = time.perf_counter()
        if s.architecture == "modules":
            out = self._unknown_drive_output()
        else:
            out = self.drive.step(t0 - start, s.period_s, self.angle, self.velocity)
        silent, stop = self.watchdog.update(answered)
        self._tell_silence(silent, t0 - start, k)
        torque = np.where(silent, 0.0, out.torque)
        torque, guarded = guard_angles(torque, self.angle, s.safety.angle_guard)
        torque, clamped = clamp_torques(torque, self.limits)
        if stop is not None:
            torque = np.zeros_like(torque)
        link.computed(time.perf_counter() - began)
        t2 = link.now()
        if s.architecture == "modules":
            # The modules' torques are theirs: the head knows only which it stops, every
            # joint past its guard whatever its torque.
            guarded = np.abs(self.angle) > s.safety.angle_guard
            stopped = guarded | silent
            self._broadcast(t0 - start, stopped)
            torque = np.where(stopped, 0.0, np.nan)
        else:
            self._write(torque)
        t3 = link.now()
        self.log.add(
            cycle=k,
            t_start=t0 - start,
            read_s=t1 - t0,
            compute_s=t2 - t1,
            write_s=t3 - t2,
            answered=answered,
            silent=silent,
            guarded=guarded,
            clamped=clamped,
            angle=self.angle,
            velocity=self.velocity,
            torque=torque,
            drive=out,
            note=stop,
        )
        if stop is not None:
            return stop
        link.sleep_until(t0 + s.period_s)
        return None

    def _tell_silence(self, silent: np.ndarray, t: float, k: int) -> None:
        """Notify the modules that have just fallen silent or answer again."""
        for j in np.flatnonzero(silent != self._silent):
            ident = self.codec.module_ids[j]
            if silent[j]:
                self.notify(
                    f"module {ident} (joint {j + 1}) silent at {t:.3f} s (cycle {k}): "
                    f"{self.watchdog.silent_for[j]} cycles without an answer, zero torque"
                )
            else:
                self.notify(
                    f"module {ident} (joint {j + 1}) answers again at {t:.3f} s (cycle {k})"
                )
        self._silent = silent.copy()

    def _read(self) -> np.ndarray:
        """Ask for the angles (and, polling with ``read_speed_torque``, speeds and torques);
        keep those that come. Returns the mask of modules whose angle came."""
        s, link, codec = self.settings, self.link, self.codec
        answered = np.zeros(len(self.index), dtype=bool)
        self._sequence = (self._sequence + 1) % codec.sequences
        if s.read == "broadcast":
            link.send(codec.position_request(codec.broadcast, self._sequence))
            self._gather(answered, link.now() + s.read_deadline_s, None)
        else:
            deadline = link.now() + s.read_deadline_s
            for ident in codec.module_ids:
                link.send(codec.position_request(ident, self._sequence))
                self._gather(answered, deadline, (ident, "position_reply"))
                if s.read_speed_torque:
                    for request, reply in (
                        (codec.speed_request, "speed_reply"),
                        (codec.torque_request, "torque_reply"),
                    ):
                        link.send(request(ident))
                        self._gather(answered, deadline, (ident, reply))
        return answered

    def _gather(self, answered: np.ndarray, deadline: float, wanted) -> None:
        """Take replies until every module has answered (or, with ``wanted`` = (module,
        kind), that one reply has come) or ``deadline`` passes."""
        link = self.link
        while True:
            message = link.recv(deadline)
            if message is None:
                return
            frame = self.codec.decode(message)
            if frame is None:
                continue
            j = self.index.get(frame.module)
            if frame.kind == "position_reply" and j is not None and self._fresh(frame):
                self._take_angle(j, frame.value, link.arrival(message))
                answered[j] = True
            if wanted is not None and (frame.module, frame.kind) == wanted:
                return
            if wanted is None and answered.all():
                return

    def _take_angle(self, j: int, angle: float, when: float) -> None:
        previous, seen = self.angle[j], self._seen_at[j]
        self.angle[j] = angle
        self._seen_at[j] = when
        if math.isnan(seen) or when <= seen:
            return
        raw = (angle - previous) / (when - seen)
        self.velocity[j] = low_pass_velocity(
            self.velocity[j], raw, when - seen, self.settings.velocity_filter_s
        )

    def _write(self, torque: np.ndarray) -> None:
        s, link, codec = self.settings, self.link, self.codec
        for j, ident in enumerate(codec.module_ids):
            link.send(codec.torque_command(ident, float(torque[j]), s.ack))
            if s.ack:
                self._await_ack(ident, link.now() + s.ack_timeout_s)
            if s.torque_pause_s > 0:
                link.sleep_until(link.now() + s.torque_pause_s)

    def _unknown_drive_output(self) -> DriveOutput:
        """What the head logs of the muscles it does not compute: NaN."""
        nan = np.full((len(self.index), 2), np.nan)
        return DriveOutput(nan[:, 0].copy(), nan, nan, nan, nan, nan, nan)

    def _broadcast(self, t: float, stopped: np.ndarray) -> None:
        """The modules architecture's write: the stimulation's phase at ``t`` (s of the run),
        or the CPG's drive and turning, to every module, then a zero torque to each module
        the head stops this period (held until the next broadcast)."""
        s, link, codec = self.settings, self.link, self.codec
        stimulation = self.drive.stimulation
        if isinstance(stimulation, CPG):
            link.send(codec.drive_broadcast(stimulation.drive, stimulation.turning, self._sequence))
        else:
            link.send(codec.stimulation_broadcast(stimulation.frequency * t, self._sequence))
        for j in np.flatnonzero(stopped):
            if s.torque_pause_s > 0:
                link.sleep_until(link.now() + s.torque_pause_s)
            link.send(codec.torque_command(codec.module_ids[j], 0.0, False))

    def _await_ack(self, ident: int, deadline: float) -> bool:
        """Wait for module ``ident``'s acknowledge until ``deadline``; whether it came."""
        while (message := self.link.recv(deadline)) is not None:
            frame = self.codec.decode(message)
            if frame is not None and frame.kind == "torque_ack" and frame.module == ident:
                return True
            if frame is not None and frame.kind == "position_reply" and self._fresh(frame):
                j = self.index.get(frame.module)
                if j is not None:  # this cycle's angle, after the read: still true
                    self._take_angle(j, frame.value, self.link.arrival(message))
        return False

    def _fresh(self, frame) -> bool:
        """Whether a position reply answers this cycle's request; a stale one is counted."""
        if frame.sequence == self._sequence:
            return True
        self.stale_replies += 1
        return False

    def _zero_torques(self) -> tuple[int, ...]:
        """Zero torque to every module, each on its own (module docstring); the ids of the
        modules whose zero was never acknowledged. A Ctrl-C meanwhile stops nothing: it is
        raised once every module has been tried."""
        unconfirmed, interrupted = [], None
        for ident in self.codec.module_ids:
            try:
                confirmed = self._zero_one(ident)
            except KeyboardInterrupt as exc:
                interrupted, confirmed = exc, False
            except Exception:  # a codec or link fault of this module's frame: try the next
                confirmed = False
            if not confirmed:
                unconfirmed.append(ident)
        if interrupted is not None:
            raise interrupted
        return tuple(unconfirmed)

    def _zero_one(self, ident: int) -> bool:
        link, s = self.link, self.settings
        zero = self.codec.torque_command(ident, 0.0, True)
        for _ in range(ZERO_TRIES):
            if not self._send_through_errors(zero, link.now() + ZERO_RETRY_S):
                return False
            if self._await_ack(ident, link.now() + s.ack_timeout_s):
                if s.torque_pause_s > 0:
                    link.sleep_until(link.now() + s.torque_pause_s)
                return True
        return False

    def _send_through_errors(self, message: can.Message, deadline: float) -> bool:
        """Send ``message``, again after each bus error until ``deadline``; whether it went."""
        while True:
            try:
                self.link.send(message)
                return True
            except BUS_ERRORS:
                if self.link.now() >= deadline:
                    return False
                self.link.sleep_until(min(deadline, self.link.now() + 1e-3))
