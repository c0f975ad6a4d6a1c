"""The head's view of its bus and its clock: send a frame, wait for one until a deadline,
read the time, sleep until a time. The controller speaks only to a link, so the same code
runs on a real bus in real time (`RealTimeLink`), against emulated modules in real time
(the same class over python-can's virtual bus, the emulator in a thread), or against
emulated modules on a simulated clock (`SimulatedLink`: deterministic and faster than real
time, for tests and studies).

Times are in s from the link's start.
"""

from __future__ import annotations

import time
from typing import Protocol

import can

# Below this much time left, sleeping gives way to spinning: the kernel's sleep overshoots
# by up to about 0.1 ms, a large part of a 2 ms period.
SPIN_S = 2e-4


class Link(Protocol):
    """What the controller needs of a bus and a clock."""

    def now(self) -> float: ...

    def send(self, message: can.Message) -> None: ...

    def recv(self, deadline: float) -> can.Message | None: ...

    def arrival(self, message: can.Message) -> float:
        """When ``message`` arrived (s; only differences between arrivals are used)."""

    def sleep_until(self, t: float) -> None: ...

    def computed(self, wall_s: float) -> None:
        """The head has just computed for ``wall_s`` s of wall time."""


class RealTimeLink:
    """A python-can bus and the wall clock (`time.perf_counter`)."""

    def __init__(self, bus: can.BusABC) -> None:
        self.bus = bus
        self._t0 = time.perf_counter()

    def now(self) -> float:
        return time.perf_counter() - self._t0

    def send(self, message: can.Message) -> None:
        # Stamped with the wall clock (`time.perf_counter`): an emulated robot in another
        # thread learns when the frame was sent, not when it got round to reading it.
        message.timestamp = time.perf_counter()
        self.bus.send(message)

    def recv(self, deadline: float) -> can.Message | None:
        """The next frame, or None once ``deadline`` has passed without one."""
        left = deadline - self.now()
        return self.bus.recv(timeout=max(0.0, left))

    def arrival(self, message: can.Message) -> float:
        """The interface's receive stamp (python-can's ``timestamp``: the kernel's for
        socketcan, the sender's on a virtual bus that keeps stamps), so that a frame read
        late out of the queue keeps the time it came; the link's clock where the interface
        gives none."""
        return float(message.timestamp) if message.timestamp else self.now()

    def sleep_until(self, t: float) -> None:
        left = t - self.now()
        if left > SPIN_S:
            time.sleep(left - SPIN_S)
        while self.now() < t:
            pass

    def computed(self, wall_s: float) -> None:
        """Real time has passed already."""


class SimulatedLink:
    """A python-can bus (the virtual one, the emulated modules on its other end) and a
    simulated clock that moves only when the head spends time: sending a frame costs
    ``send_s`` before it goes on the bus, taking one in ``receive_s``, a cycle's
    computation ``compute_s`` (the head's, not this machine's, so that a run is
    deterministic); waiting lets the ``emulator`` run
    (`salamuscle.robot.emulator.EmulatedRobot`) up to the time waited for."""

    def __init__(
        self,
        bus: can.BusABC,
        emulator,
        send_s: float = 0.0,
        receive_s: float = 0.0,
        compute_s: float = 0.0,
    ) -> None:
        self.bus = bus
        self.emulator = emulator
        self.send_s, self.receive_s, self.compute_s = send_s, receive_s, compute_s
        self._now = 0.0
        self._taken = 0  # frames the emulator has sent that this link has taken

    def now(self) -> float:
        return self._now

    def _advance(self, t: float) -> None:
        self.emulator.run_until(t)
        self._now = max(self._now, t)

    def send(self, message: can.Message) -> None:
        # The head's software hands the frame to its CAN controller, then it goes out.
        self._advance(self._now + self.send_s)
        message.timestamp = self._now
        self.bus.send(message)
        self.emulator.take_frames()

    def recv(self, deadline: float) -> can.Message | None:
        while True:
            # The bus is read only when the modules have sent something: a read of an empty
            # python-can queue costs as much as a frame.
            if self.emulator.sent_to_head > self._taken:
                message = self.bus.recv(timeout=0.0)
                if message is not None:
                    self._taken += 1
                    self._advance(self._now + self.receive_s)
                    return message
            upcoming = self.emulator.next_event_time()
            if upcoming is None or upcoming > deadline:
                self._advance(max(deadline, self._now))
                return None
            self._advance(max(upcoming, self._now))

    def arrival(self, message: can.Message) -> float:
        """When the emulated module's frame reached the bus's end (simulated s)."""
        return float(message.timestamp)

    def sleep_until(self, t: float) -> None:
        self._advance(max(t, self._now))

    def computed(self, wall_s: float) -> None:
        """The simulated head took ``compute_s``, whatever this machine took."""
        self._advance(self._now + self.compute_s)
