"""The bus protocol of the modular robot (thesis 5.3), as data: a DBC file names the frames
and their signals (`LAYOUTS` says where each kind of frame lives), and
`salamuscle.robot.codec.Codec` turns physical values into `can.Message` and back through
cantools, never by hand-packed bytes.

The head (master) asks the joint modules (slaves) for their angle, speed or torque, one
module id at a time or all at once through the broadcast address (``protocol.broadcast``,
0x1F in the thesis' firmware v6); every reply carries the sender's id in its ``sdn``
signal, so the head waits for one I2C round trip instead of one per module (thesis
5.3.4). A torque command may ask for an acknowledge (thesis 5.3.3). A position request
carries the head's cycle number (``seq``, modulo 256) and its reply echoes it, so that a
reply that comes late is told from the next cycle's (this project's addition).

The shipped layout (``data/salamander_modules.dbc``) is this project's choice: the real
firmware's is not published. A lab passes its own DBC; messages and signals are found by
the names in `LAYOUTS`. docs/robot-protocol.md has the frame table.

Units and signs, as in `salamuscle.model.joint`: angles in rad, > 0 bending the joint to the
left; speeds in rad/s, the angle's time derivative; torques in N*m, > 0 acting to increase
the angle. On the bus a value is counts (the DBC signal's value): the physical value times
its `ProtocolConfig` scale, rounded to the nearest count.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import cantools
from cantools.database.can import Database, Signal

from salamuscle.base.errors import InputError

BUILTIN = "builtin"  # the value of protocol.dbc that names the packaged DBC
DBC_FILE = "salamander_modules.dbc"
# Counts per unit of the CPG's drive and turning, and of an oscillator's amplitude, fixed
# by the protocol (a lab's firmware has no older scale for them): 1/1000 resolution.
DRIVE_COUNTS = 1000.0
AMPLITUDE_COUNTS = 1000.0
# An oscillator frame's time stamp: counts per s (0.2 ms each), counted from the drive
# broadcast the frame's ``sync`` names; the signal's top count says "no broadcast yet".
STAMP_COUNTS = 5000.0


@dataclass(frozen=True)
class Layout:
    """Where one kind of frame lives in the DBC: its ``message``, the ``address`` signal
    holding a module id (``dst`` towards a module, ``sdn`` from one) and, for frames that
    carry a value, its signal, the `ProtocolConfig` attribute that scales it into counts
    and its physical unit; ``flag`` is TorqueCommand's acknowledge request; ``sequence``
    the cycle number a position request carries and its reply echoes (for an oscillator
    frame, which broadcast its stamp counts from). A value without a
    ``scale`` spans its signal's whole range: counts per unit = the range's size (the
    stimulation phase, in cycles), and such a value is taken modulo 1 when sent; a number
    for ``scale`` is counts per unit fixed by the protocol itself. A frame with more than
    one value names the others in ``extra``, each (signal, scale, unit) as above. An
    ``optional`` frame may be missing from a DBC; only what uses it needs it (the modules
    architecture's broadcasts and the modules' oscillator states)."""

    message: str
    address: str
    value: str | None = None
    scale: str | float | None = None
    unit: str | None = None
    flag: str | None = None
    sequence: str | None = None
    optional: bool = False
    extra: tuple[tuple[str, str | float | None, str], ...] = ()

    @property
    def values(self) -> tuple[tuple[str, str | float | None, str | None], ...]:
        """Every value the frame carries, (signal, scale, unit), its main value first."""
        main = () if self.value is None else ((self.value, self.scale, self.unit),)
        return main + self.extra

    @property
    def signals(self) -> tuple[str, ...]:
        """The signals the DBC message must have."""
        names = (self.address, self.flag, *(v[0] for v in self.values), self.sequence)
        return tuple(s for s in names if s is not None)

    @property
    def from_module(self) -> bool:
        """Whether a module sends it: its address is the sender (sdn), never the broadcast."""
        return self.address == "sdn"


LAYOUTS: dict[str, Layout] = {
    "position_request": Layout("PositionRequest", "dst", sequence="seq"),
    "position_reply": Layout(
        "PositionReply", "sdn", "position", "angle_counts_per_rad", "rad", sequence="seq"
    ),
    "speed_request": Layout("SpeedRequest", "dst"),
    "speed_reply": Layout("SpeedReply", "sdn", "speed", "speed_counts_per_rad_s", "rad/s"),
    "torque_request": Layout("TorqueRequest", "dst"),
    "torque_reply": Layout("TorqueReply", "sdn", "torque", "torque_counts_per_nm", "N*m"),
    "torque_command": Layout(
        "TorqueCommand", "dst", "torque", "torque_counts_per_nm", "N*m", flag="ack"
    ),
    "torque_ack": Layout("TorqueAck", "sdn"),
    # The modules architecture (docs/robot.md, "The muscles in the modules"): the head's
    # stimulation phase, once a period, from which every module computes its own muscles.
    "stimulation_broadcast": Layout(
        "StimulationBroadcast", "dst", "phase", unit="cycles", sequence="seq", optional=True
    ),
    # The modules architecture with a CPG (docs/robot.md, "The CPG in the modules"): the
    # head's drive and turning once a period, and each module's two oscillators, phases
    # and amplitudes, to its neighbours (and the head) every few ms.
    "drive_broadcast": Layout(
        "DriveBroadcast",
        "dst",
        "drive",
        DRIVE_COUNTS,
        "",
        sequence="seq",
        optional=True,
        extra=(("turning", DRIVE_COUNTS, ""),),
    ),
    "oscillator_state": Layout(
        "OscillatorState",
        "sdn",
        "phase_left",
        unit="cycles",
        sequence="sync",
        optional=True,
        extra=(
            ("phase_right", None, "cycles"),
            ("amplitude_left", AMPLITUDE_COUNTS, ""),
            ("amplitude_right", AMPLITUDE_COUNTS, ""),
            ("stamp", STAMP_COUNTS, "s"),
        ),
    ),
}


def read_dbc(dbc: str | Path) -> Database:
    """The DBC file ``dbc`` (`BUILTIN`: the packaged one), refused in one sentence unless it
    holds every message and signal of `LAYOUTS` (an optional message may be missing) as
    plain standard-id frames with distinct ids."""
    if dbc == BUILTIN:
        resource = resources.files("salamuscle.robot").joinpath("data", DBC_FILE)
        with resources.as_file(resource) as path:
            return read_dbc(path)
    try:
        database = cantools.database.load_file(dbc, database_format="dbc")
    except OSError as exc:
        raise InputError(f"cannot read {dbc}: {exc.strerror}.") from None
    except (cantools.database.Error, ValueError) as exc:
        reason = " ".join(str(exc).split())
        raise InputError(f"{dbc} is not a valid DBC file: {reason}.") from None
    _check_layouts(dbc, database)
    return database


def _check_layouts(dbc: str | Path, database: Database) -> None:
    owners: dict[int, str] = {}
    for layout in LAYOUTS.values():
        try:
            message = database.get_message_by_name(layout.message)
        except KeyError:
            if layout.optional:
                continue
            needed = ", ".join(x.message for x in LAYOUTS.values() if not x.optional)
            raise InputError(
                f"{dbc} has no message {layout.message!r}; salamuscle needs {needed}."
            ) from None
        names = {s.name for s in message.signals}
        missing = [s for s in layout.signals if s not in names]
        if missing:
            raise InputError(
                f"{dbc}: message {layout.message} has no signal {missing[0]!r}; it needs "
                f"{', '.join(layout.signals)}."
            )
        if message.is_extended_frame or message.is_multiplexed() or message.is_container:
            raise InputError(
                f"{dbc}: message {layout.message} must be a plain frame with a standard 11-bit "
                "id (not extended, multiplexed or a container)."
            )
        if message.frame_id in owners:
            raise InputError(
                f"{dbc}: messages {owners[message.frame_id]} and {layout.message} share the id "
                f"0x{message.frame_id:03X}, so their frames could not be told apart."
            )
        owners[message.frame_id] = layout.message


def signal_range(signal: Signal) -> tuple[float, float]:
    """The values ``signal`` may carry, in the DBC's units: its declared minimum and maximum,
    narrowed to what its bits can hold."""
    if signal.is_float:
        low, high = -math.inf, math.inf
    else:
        if signal.is_signed:
            raw = (-(1 << (signal.length - 1)), (1 << (signal.length - 1)) - 1)
        else:
            raw = (0, (1 << signal.length) - 1)
        low, high = sorted(signal.conversion.raw_to_scaled(r, False) for r in raw)
    if signal.minimum is not None:
        low = max(low, signal.minimum)
    if signal.maximum is not None:
        high = min(high, signal.maximum)
    return low, high
