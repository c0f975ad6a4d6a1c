"""The robot emulated behind its CAN bus: joint modules that answer as the firmware does,
with its timing, and behind them the plant, the engine's robot in water
(`salamuscle.Plant`), advanced with the torques the modules received.

What a module does (thesis 5.1, 5.3): the PIC on the bus takes a frame addressed to it (or
to the broadcast address), asks the motor PIC over I2C (``i2c_s``, much slower than the
bus), and answers: a position request with the joint's angle, a torque command by setting
the motor's torque (and an acknowledge if asked). While its I2C is busy it keeps up to
``module_buffer`` frames and drops the rest. The bus carries one frame at a time, each for
its bit time at the bit rate; the head's transmit buffer holds ``head_tx_buffer`` frames
waiting for the bus and drops what comes beyond (the thesis' "few microseconds pause"
between torque frames avoids that). The motor follows its commanded torque with a first
order lag (``motor_time_constant_s``); the encoder reads the motor's side of a compliant
joint, theta + tau/``compliance_nm_per_rad``, quantised by the protocol's counts and with
Gaussian noise (``angle_noise_rad``).

The same event core runs on a simulated clock (`salamuscle.robot.link.SimulatedLink` calls
`run_until` as the head spends time: deterministic, faster than real time) or on the wall
clock (`start_realtime`: a thread keeps it up with real time). Times in s.
"""

from __future__ import annotations

import heapq
import itertools
import math
import threading
import time
from collections import Counter
from dataclasses import dataclass, field

import can
import numpy as np

from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.model.morphology import Robot
from salamuscle.model.water import Water
from salamuscle.plant import Plant
from salamuscle.robot.codec import Codec

# Bits of a standard-id data frame besides its data (start of frame to interframe space),
# and the worst-case stuff bits over the part that is stuffed (34 bits + the data).
FRAME_OVERHEAD_BITS = 47


def frame_bits(data_bytes: int) -> int:
    """Bits on the wire of a standard-id CAN data frame of ``data_bytes`` bytes, with the
    worst case of bit stuffing (one stuff bit per 4 of the 34 + 8n stuffed bits)."""
    return FRAME_OVERHEAD_BITS + 8 * data_bytes + (34 + 8 * data_bytes - 1) // 4


@dataclass(frozen=True)
class Timing:
    """The emulated robot's latencies (s) and imperfections; the defaults are calibrated on
    the thesis' loop-time ladder (docs/robot.md): ``head_send_s`` and ``head_receive_s`` the
    head's cost of one frame out and in, ``head_compute_s`` its computation per cycle,
    ``i2c_s`` a module's transaction between its two microcontrollers; without
    ``frames_take_time`` a frame crosses the bus in no time (an infinite bit rate)."""

    head_send_s: float = 0.44e-3
    head_receive_s: float = 0.05e-3
    head_compute_s: float = 0.3e-3
    i2c_s: float = 0.33e-3
    module_buffer: int = 2
    head_tx_buffer: int = 3
    motor_time_constant_s: float = 2e-3
    angle_noise_rad: float = 2e-4
    compliance_nm_per_rad: float = math.inf
    frames_take_time: bool = True

    def __post_init__(self) -> None:
        for name in ("head_send_s", "head_receive_s", "head_compute_s", "i2c_s"):
            validation.at_least(name, getattr(self, name), 0.0, " s")
        validation.at_least("motor_time_constant_s", self.motor_time_constant_s, 0.0, " s")
        validation.at_least("angle_noise_rad", self.angle_noise_rad, 0.0, " rad")
        if not self.compliance_nm_per_rad > 0:
            raise InputError(
                f"compliance_nm_per_rad must be > 0 (inf: rigid), got {self.compliance_nm_per_rad}."
            )
        for name in ("module_buffer", "head_tx_buffer"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InputError(f"{name} must be a whole number >= 1, got {value!r}.")

    @classmethod
    def ideal(cls) -> Timing:
        """No latency (frames included), no lag, no noise, rigid joints: the controller meets
        the plant alone."""
        return cls(0.0, 0.0, 0.0, 0.0, 2, 3, 0.0, 0.0, math.inf, frames_take_time=False)


@dataclass(frozen=True)
class Faults:
    """Faults to inject: each reply lost with ``lost_reply_probability``; every reply
    ``late_reply_s`` late; modules that die (stop answering and drop their torque to zero)
    at given times, ``dead_modules`` {module id: s}; another node on the bus sending
    ``flood_frames_per_s`` 8-byte frames at a higher priority; each module missing each
    stimulation or drive broadcast with ``lost_broadcast_probability`` (the modules
    architecture) and each neighbour's oscillator frame with ``lost_state_probability``
    (the modules running a CPG); ``seed`` for the draws."""

    lost_reply_probability: float = 0.0
    late_reply_s: float = 0.0
    dead_modules: dict[int, float] = field(default_factory=dict)
    flood_frames_per_s: float = 0.0
    lost_broadcast_probability: float = 0.0
    lost_state_probability: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        validation.in_closed("lost_reply_probability", self.lost_reply_probability, 0.0, 1.0)
        for name in ("lost_broadcast_probability", "lost_state_probability"):
            validation.in_closed(name, getattr(self, name), 0.0, 1.0)
        validation.at_least("late_reply_s", self.late_reply_s, 0.0, " s")
        validation.at_least("flood_frames_per_s", self.flood_frames_per_s, 0.0, " frames/s")


@dataclass
class _Module:
    ident: int
    joint: int
    busy_until: float = 0.0
    queue: list = field(default_factory=list)


@dataclass(frozen=True)
class ReceivedFrame:
    """A frame a module took off the bus: when (s), which module, what (the decoded kind
    and value)."""

    time: float
    module: int
    kind: str
    value: float | None


class EmulatedRobot:
    """Emulated modules ``config.module_ids`` driving ``robot`` (one module per actuated
    joint, in order) in ``water``, on the module side of ``bus``; the plant steps ``dt``.
    With ``firmware`` (one `salamuscle.robot.firmware.ModuleFirmware` per module, in joint
    order) the modules compute their own muscles at their own rate from the head's
    stimulation broadcasts (the modules architecture); ``module_log`` keeps each tick."""

    def __init__(
        self,
        robot: Robot,
        config,
        bus: can.BusABC,
        timing: Timing | None = None,
        faults: Faults | None = None,
        *,
        water: Water | None = None,
        dt: float = 1e-3,
        motor_armature: float = 0.0,
        initial_angles=None,
        firmware: list | None = None,
    ) -> None:
        if len(config.module_ids) != robot.n_joints:
            raise InputError(
                f"the configuration names {len(config.module_ids)} modules, robot "
                f"{robot.name!r} has {robot.n_joints} actuated joints."
            )
        self.robot = robot
        self.codec = Codec(config)
        self.bus = bus
        self.timing = Timing() if timing is None else timing
        self.faults = Faults() if faults is None else faults
        unknown = set(self.faults.dead_modules) - set(config.module_ids)
        if unknown:
            raise InputError(f"dead module {min(unknown)} is not a configured module id.")
        scale = 1.0 / config.bus.bitrate if self.timing.frames_take_time else 0.0
        self.frame_s = {n: frame_bits(n) * scale for n in range(9)}
        self.plant = Plant(
            robot,
            water=water,
            dt=dt,
            motor_armature=motor_armature,
            motor_time_constant=self.timing.motor_time_constant_s,
            initial_angles=initial_angles,
        )
        self.modules = {ident: _Module(ident, j) for j, ident in enumerate(config.module_ids)}
        na = robot.n_joints
        self.commanded = np.zeros(na)
        self.received: list[ReceivedFrame] = []
        self.dropped: Counter[str] = Counter()
        self.record: list = []  # the plant's states (`salamuscle.plant.PlantState`) as it steps
        self.pending: dict[int, tuple[float, float]] = {}  # joint -> (time, command)
        self._events: list = []
        self._order = itertools.count()
        self._bus_free = 0.0
        self._tx_pending: list[float] = []  # when each frame in the head's buffer leaves it
        self._rng = np.random.default_rng(self.faults.seed)
        self._now = 0.0
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._wall = False  # on the wall clock (a real-time thread), not a simulated one
        self._sent = 0
        # The first instant the body's state stopped being finite (None: it has not). From
        # then on the plant is frozen at its last finite state, which the modules report.
        self.unstable_at: float | None = None
        self._finite = self.plant.state
        if self.faults.flood_frames_per_s > 0:
            self._schedule(0.0, "flood", None)
        for ident, at in self.faults.dead_modules.items():
            self._schedule(at, "die", ident)
        self._dead: set[int] = set()
        # The modules architecture: each module's firmware (`salamuscle.robot.firmware`), in
        # joint order, ticking at its own rate; what each tick computed, by module id.
        if firmware is not None and len(firmware) != na:
            raise InputError(f"{len(firmware)} module firmwares for {na} modules.")
        self.firmware = (
            {} if firmware is None else dict(zip(config.module_ids, firmware, strict=True))
        )
        self.module_log: dict[int, list] = {ident: [] for ident in self.firmware}
        state_bytes = self.codec.frame_bytes("oscillator_state")
        for ident, module_firmware in self.firmware.items():
            # The firmware knows its own bus: an oscillator frame's time on it, and how
            # many broadcasts the frame's sync tells apart.
            module_firmware.frame_s = self.frame_s[state_bytes] if state_bytes else 0.0
            module_firmware.syncs = self.codec.syncs
            module_firmware.warm_up()
            self._schedule(0.0, "tick", ident)
        self._keep()

    # The event core.
    def _schedule(self, t: float, kind: str, payload) -> None:
        heapq.heappush(self._events, (t, next(self._order), kind, payload))

    def next_event_time(self) -> float | None:
        """When the next thing happens on the emulated side (None: nothing pending)."""
        with self._lock:
            return self._events[0][0] if self._events else None

    def run_until(self, t: float) -> None:
        """Play every event up to time ``t``; the plant advances when an event needs it."""
        with self._lock:
            while self._events and self._events[0][0] <= t:
                when, _, kind, payload = heapq.heappop(self._events)
                self._now = max(self._now, when)
                self._handle(when, kind, payload)
            self._now = max(self._now, t)

    def take_frames(self) -> None:
        """Take the frames the head has put on the bus (a `SimulatedLink` calls this after
        each of its sends; the real-time thread reads the bus itself)."""
        with self._lock:
            while (message := self.bus.recv(timeout=0.0)) is not None:
                self._from_head(message)

    @property
    def sent_to_head(self) -> int:
        """How many frames the modules have put on the bus so far."""
        return self._sent

    def _on_bus(self, start: float, data_bytes: int) -> float:
        """Occupy the bus from ``start`` (or once it is free) for one frame; its end."""
        begin = max(start, self._bus_free)
        self._bus_free = begin + self.frame_s[data_bytes]
        return self._bus_free

    def _from_head(self, message: can.Message) -> None:
        sent = float(message.timestamp)
        if self._wall:
            # A `RealTimeLink` stamps `time.perf_counter()`: the thread may read a frame a
            # little after it was sent, and its timing starts from the stamp. A bus that
            # does not keep the stamp puts its own epoch time there: then, now.
            sent = min(sent - self._t0, self._clock())
        self._tx_pending = [t for t in self._tx_pending if t > sent]
        if len(self._tx_pending) >= self.timing.head_tx_buffer:
            self.dropped["head transmit buffer full"] += 1
            return
        arrival = self._on_bus(sent, len(message.data))
        self._tx_pending.append(arrival)
        self._schedule(arrival, "deliver", message)

    def _handle(self, t: float, kind: str, payload) -> None:
        if kind == "deliver":
            self._deliver(t, payload)
        elif kind == "i2c":
            self._transaction_done(t, *payload)
        elif kind == "send":
            self._send(t, payload)
        elif kind == "state":
            self._state_on_bus(t, *payload)
        elif kind == "flood":
            self._on_bus(t, 8)
            self._schedule(t + 1.0 / self.faults.flood_frames_per_s, "flood", None)
        elif kind == "tick":
            self._tick(t, payload)
        elif kind == "motor":
            self._motor(t, *payload)
        elif kind == "die":
            self._dead.add(payload)
            module = self.modules[payload]
            module.queue.clear()
            self._command(t, module.joint, 0.0)

    def _deliver(self, t: float, message: can.Message) -> None:
        frame = self.codec.decode(message)
        if frame is None or frame.kind.endswith(("reply", "ack")):
            return
        targets = (
            list(self.modules.values())
            if frame.module == self.codec.broadcast
            else [self.modules[frame.module]]
        )
        for module in targets:
            if module.ident in self._dead:
                continue
            self.received.append(ReceivedFrame(t, module.ident, frame.kind, frame.value))
            if frame.kind in ("stimulation_broadcast", "drive_broadcast"):
                # The bus PIC keeps the phase (or drive) itself: no I2C transaction.
                lost = self.faults.lost_broadcast_probability
                if lost > 0 and self._rng.random() < lost:
                    continue
                firmware = self.firmware.get(module.ident)
                if firmware is not None and frame.kind == "stimulation_broadcast":
                    firmware.on_broadcast(t, frame.value)
                elif firmware is not None:
                    firmware.on_drive(t, frame.value, frame.extra[0], frame.sequence)
                continue
            if module.busy_until > t:
                if len(module.queue) >= self.timing.module_buffer:
                    self.dropped[f"module {module.ident} buffer full"] += 1
                else:
                    module.queue.append(frame)
                continue
            self._start(t, module, frame)

    def _start(self, t: float, module: _Module, frame) -> None:
        module.busy_until = t + self.timing.i2c_s
        self._schedule(module.busy_until, "i2c", (module.ident, frame))

    def _transaction_done(self, t: float, ident: int, frame) -> None:
        module = self.modules[ident]
        if ident in self._dead:
            return
        reply = None
        j = module.joint
        if frame.kind == "torque_command":
            if ident in self.firmware:
                self.firmware[ident].on_torque_command(frame.value)
            self._command(t, j, frame.value)
            if frame.ack:
                reply = self.codec.torque_ack(ident)
        else:
            self._advance_plant(t)
            state = self._finite
            if frame.kind == "position_request":
                angle = self._measured_angle(j)
                reply = self.codec.position_reply(ident, angle, frame.sequence)
            elif frame.kind == "speed_request":
                reply = self.codec.speed_reply(ident, float(state.joint_velocities[0, j]))
            elif frame.kind == "torque_request":
                reply = self.codec.torque_reply(ident, float(state.applied[0, j]))
        if reply is not None:
            lost = self._rng.random() < self.faults.lost_reply_probability
            if not lost:
                ready = t + self.faults.late_reply_s
                self._schedule(self._on_bus(ready, len(reply.data)), "send", reply)
        if module.queue:
            self._start(t, module, module.queue.pop(0))

    def _tick(self, t: float, ident: int) -> None:
        """One loop of module ``ident``'s firmware: it reads its encoder, computes its
        muscles and sends its motor the torque over I2C (``i2c_s``, which holds the module's
        bus frames meanwhile); the next loop one firmware period on."""
        if ident in self._dead:
            return
        module, firmware = self.modules[ident], self.firmware[ident]
        self._advance_plant(t)
        out = firmware.tick(t, self._measured_angle(module.joint))
        self.module_log[ident].append((t, out))
        if firmware.state_due(t):
            # The bus PIC sends the oscillators to every node, with no I2C transaction.
            phases, amplitudes, sync, stamp = firmware.state_frame()
            low, high = self.codec.value_range("oscillator_state", 2)
            amplitudes = tuple(min(max(a, low), high) for a in amplitudes)
            message = self.codec.oscillator_state(ident, phases, amplitudes, sync, stamp)
            self._schedule(self._on_bus(t, len(message.data)), "state", (ident, message))
        # The torque goes to the motor PIC once the I2C is free (a frame's transaction may
        # hold it); frames that come meanwhile wait in the module's buffer.
        module.busy_until = max(t, module.busy_until) + self.timing.i2c_s
        self._schedule(module.busy_until, "motor", (ident, out.torque))
        self._schedule(t + firmware.period, "tick", ident)

    def _state_on_bus(self, t: float, ident: int, message: can.Message) -> None:
        """Module ``ident``'s oscillator frame has crossed the bus at ``t``: every other
        living module takes it (each may miss it, ``lost_state_probability``), and the head
        gets it as any frame on the bus."""
        frame = self.codec.decode(message)
        phases, amplitudes = (frame.value, frame.extra[0]), frame.extra[1:3]
        stamp = self.codec.stamp_of(frame)
        joint = self.modules[ident].joint
        lost = self.faults.lost_state_probability
        for other, firmware in self.firmware.items():
            if other == ident or other in self._dead:
                continue
            if lost > 0 and self._rng.random() < lost:
                continue
            firmware.on_state(t, joint, phases, amplitudes, frame.sequence, stamp)
        message.timestamp = t
        self.bus.send(message)
        self._sent += 1

    def _motor(self, t: float, ident: int, torque: float) -> None:
        """Module ``ident``'s firmware torque reached its motor; its I2C takes the next
        waiting frame."""
        if ident in self._dead:
            return
        module = self.modules[ident]
        self._command(t, module.joint, torque)
        if module.queue and module.busy_until <= t:
            self._start(t, module, module.queue.pop(0))

    def _measured_angle(self, j: int) -> float:
        state = self._finite
        theta = float(state.joint_angles[0, j])
        twist = float(state.applied[0, j]) / self.timing.compliance_nm_per_rad
        noise = (
            self._rng.normal(0.0, self.timing.angle_noise_rad)
            if self.timing.angle_noise_rad
            else 0.0
        )
        return theta + twist + noise

    def _send(self, t: float, message: can.Message) -> None:
        message.timestamp = t
        self.bus.send(message)
        self._sent += 1

    def _advance_plant(self, t: float) -> None:
        """Step the plant up to ``t`` on its own grid (the plant is advanced only when
        something needs its state: an angle is read, or a motor gets a second command
        before the first took effect). Commands delivered meanwhile switch in at the step
        nearest their arrival; the motors' lag is the plant's own."""
        plant = self.plant
        start = plant.state.time
        steps = math.floor((t - start) / plant.dt + 1e-9)
        if steps <= 0 or self.unstable_at is not None:
            return
        switch_at = np.full(self.robot.n_joints, np.inf)
        then = self.commanded.copy()
        for j, (when, value) in self.pending.items():
            switch_at[j], then[j] = when, value
        state = plant.step(self.commanded, steps, switch_at=switch_at, then=then)
        if not (np.isfinite(state.joint_angles).all() and np.isfinite(state.head_pose).all()):
            self.unstable_at = start + steps * plant.dt
            return
        self._finite = state
        taken = [
            j for j, (when, _) in self.pending.items() if when - start <= (steps - 0.5) * plant.dt
        ]
        for j in taken:
            del self.pending[j]
        self.commanded = state.commanded[0].copy()
        self._keep()

    def _command(self, t: float, j: int, torque: float) -> None:
        """Motor j is commanded ``torque`` from time ``t`` on."""
        if j in self.pending:
            self._advance_plant(t)
        if j in self.pending:  # both within one plant step: the later command wins
            del self.pending[j]
        self.pending[j] = (t, torque)

    def _keep(self) -> None:
        self.record.append(self.plant.state)

    # Real time.
    def _clock(self) -> float:
        return time.perf_counter() - self._t0

    def start_realtime(self) -> None:
        """Run the modules and the plant in a thread, kept up with the wall clock (the head
        uses a `RealTimeLink` on the other end of the bus, which stamps its frames with
        `time.perf_counter`; the bus must preserve timestamps)."""
        # The plant's compiled step is loaded here, not in the thread: a compile there holds
        # its lock, and the modules answer nothing meanwhile.
        Plant(self.robot, dt=self.plant.dt).step(np.zeros(self.robot.n_joints), 1)
        self._t0 = time.perf_counter()
        self._wall = True
        self._thread = threading.Thread(target=self._realtime, name="emulated-robot", daemon=True)
        self._thread.start()

    def _realtime(self) -> None:
        while not self._stop.is_set():
            self.run_until(self._clock())
            upcoming = self.next_event_time()
            wait = 2e-4 if upcoming is None else min(2e-4, max(0.0, upcoming - self._clock()))
            message = self.bus.recv(timeout=wait)
            if message is not None:
                with self._lock:
                    self.run_until(self._clock())
                    self._from_head(message)

    def finish(self, t: float | None = None) -> None:
        """Play the events up to ``t`` (default: now, and the transactions under way) and
        bring the plant up to it; a real-time thread stops first."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join(timeout=5.0)
            self._thread = None
            self.take_frames()  # what the head sent since the thread's last read
            t = self._clock() + self.timing.i2c_s + 1e-3 if t is None else t
        t = self._now if t is None else t
        with self._lock:
            self.run_until(t)
            self._advance_plant(t)
