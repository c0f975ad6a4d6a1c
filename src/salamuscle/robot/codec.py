"""Physical values to CAN frames and back for one robot configuration: `Codec` encodes the
frames of `salamuscle.robot.protocol.LAYOUTS` through cantools, with the configuration's
DBC, scales, module ids and broadcast address, and decodes what arrives into `Frame`s.
Units and signs are the protocol's (its module docstring)."""

from __future__ import annotations

import logging
import math
from collections import Counter
from dataclasses import dataclass

import can
from cantools.database.can import Message

from salamuscle.base.errors import InputError
from salamuscle.robot.config import RobotConfig
from salamuscle.robot.protocol import LAYOUTS, Layout, signal_range

# Why decode refused a frame: the keys of `Codec.rejected`.
REASONS = (
    "unknown id",
    "extended id",
    "remote frame",
    "error frame",
    "wrong length",
    "out of range",
)


_log = logging.getLogger("salamuscle.robot")


@dataclass(frozen=True)
class Frame:
    """One decoded frame. ``kind``: a key of `LAYOUTS`; ``module``: the dst of a request or
    command (a module id or the broadcast address) or the sdn of a reply or acknowledge;
    ``value``: rad, rad/s or N*m (None for requests and acknowledges); ``ack``: for a torque
    command, whether it asks for an acknowledge (None otherwise); ``sequence``: the cycle
    number of a position request, or of the request a position reply answers (None
    otherwise); ``extra``: a frame's further values, in its layout's order (the turning
    of a drive broadcast; the right phase and both amplitudes of an oscillator state)."""

    kind: str
    module: int
    value: float | None = None
    ack: bool | None = None
    sequence: int | None = None
    extra: tuple[float, ...] = ()


@dataclass(frozen=True)
class _Spec:
    """One kind of frame as this codec speaks it."""

    kind: str
    layout: Layout
    message: Message
    ranges: dict[str, tuple[float, float]]  # signal name -> allowed values, DBC units
    scales: tuple[float, ...]  # counts per physical unit of each value, in layout order
    wraps: tuple[bool, ...]  # whether each value is a phase, taken modulo 1 when sent


class Codec:
    """Encodes and decodes the frames of `LAYOUTS` for one `RobotConfig`: its DBC (loaded
    once, when the configuration was made), its scales, its module ids and broadcast address.

    Encoders refuse, with an InputError, a module id that is not configured (requests and
    commands may also go to ``broadcast``) and a value that does not fit its signal.
    `decode` never raises: it returns None and counts the reason in ``rejected``.
    """

    def __init__(self, config: RobotConfig) -> None:
        self.config = config
        self.module_ids: tuple[int, ...] = config.module_ids
        self.broadcast: int = config.protocol.broadcast
        self.rejected: Counter[str] = Counter()
        self._modules = frozenset(self.module_ids)
        self._addresses = self._modules | {self.broadcast}
        database = config.protocol.database
        self._specs: dict[str, _Spec] = {}
        for kind, layout in LAYOUTS.items():
            try:
                message = database.get_message_by_name(layout.message)
            except KeyError:  # an optional frame this DBC lacks (`read_dbc` checked)
                continue
            ranges = {s: signal_range(message.get_signal_by_name(s)) for s in layout.signals}
            scales = []
            for signal, scale, _ in layout.values:
                if scale is None:  # the whole range per unit: a phase
                    low, high = ranges[signal]
                    scale = high - low + 1
                elif isinstance(scale, str):
                    scale = getattr(config.protocol, scale)
                scales.append(float(scale))
            wraps = [scale is None for _, scale, _ in layout.values]
            self._specs[kind] = _Spec(kind, layout, message, ranges, tuple(scales), tuple(wraps))
        self._by_id = {spec.message.frame_id: spec for spec in self._specs.values()}
        # How many cycle numbers a position request can carry: the head's run modulo this.
        request = self._specs["position_request"]
        self.sequences = int(request.ranges[request.layout.sequence][1]) + 1
        # How many drive broadcasts an oscillator frame's sync tells apart.
        state = self._specs.get("oscillator_state")
        self.syncs = 1 if state is None else int(state.ranges[state.layout.sequence][1]) + 1

    # Frames the head sends.
    def position_request(self, dst: int, sequence: int = 0) -> can.Message:
        """Ask module ``dst`` (every module: ``dst = broadcast``) for its joint angle, in the
        head's cycle ``sequence`` (0 .. `sequences` - 1)."""
        return self._encode("position_request", dst, sequence=sequence)

    def speed_request(self, dst: int) -> can.Message:
        """Ask module ``dst`` (every module: ``dst = broadcast``) for its joint speed."""
        return self._encode("speed_request", dst)

    def torque_request(self, dst: int) -> can.Message:
        """Ask module ``dst`` (every module: ``dst = broadcast``) for its joint torque."""
        return self._encode("torque_request", dst)

    def torque_command(self, dst: int, torque_nm: float, ack: bool) -> can.Message:
        """Set module ``dst``'s torque to ``torque_nm`` N*m (> 0 increases the angle); with
        ``ack`` the module answers with a torque acknowledge once it has taken it."""
        return self._encode("torque_command", dst, torque_nm, ack)

    def stimulation_broadcast(self, phase_cycles: float, sequence: int = 0) -> can.Message:
        """The stimulation's phase, ``phase_cycles`` (taken modulo 1), to every module, in
        the head's period ``sequence``: the modules architecture's one frame a period.
        Refused when the DBC has no such message."""
        self._require("stimulation_broadcast", "the modules architecture sends")
        return self._encode(
            "stimulation_broadcast", self.broadcast, phase_cycles, sequence=sequence
        )

    def drive_broadcast(self, drive: float, turning: float, sequence: int = 0) -> can.Message:
        """The CPG's ``drive`` and ``turning`` (the left-right drive difference) to every
        module, in the head's period ``sequence``: the modules architecture's one frame a
        period when the modules run the CPG. Refused when the DBC has no such message."""
        self._require("drive_broadcast", "the modules architecture with a CPG sends")
        return self._encode(
            "drive_broadcast", self.broadcast, drive, sequence=sequence, extra=(turning,)
        )

    def frame_bytes(self, kind: str) -> int | None:
        """The data length of a ``kind`` frame in this DBC (None: the DBC has none)."""
        spec = self._specs.get(kind)
        return None if spec is None else spec.message.length

    def value_range(self, kind: str, index: int = 0) -> tuple[float, float]:
        """The physical values (low, high) the ``index``-th value of a ``kind`` frame
        holds (its signal's range over its scale)."""
        spec = self._specs[kind]
        low, high = spec.ranges[spec.layout.values[index][0]]
        return low / spec.scales[index], high / spec.scales[index]

    # Frames a module sends (for emulated modules).
    def position_reply(self, sdn: int, angle_rad: float, sequence: int = 0) -> can.Message:
        """Module ``sdn``'s joint angle, rad (> 0 bent to the left), answering the position
        request of cycle ``sequence``."""
        return self._encode("position_reply", sdn, angle_rad, sequence=sequence)

    def speed_reply(self, sdn: int, rad_s: float) -> can.Message:
        """Module ``sdn``'s joint speed, rad/s (> 0 while the angle increases)."""
        return self._encode("speed_reply", sdn, rad_s)

    def torque_reply(self, sdn: int, torque_nm: float) -> can.Message:
        """Module ``sdn``'s joint torque, N*m (> 0 acts to increase the angle)."""
        return self._encode("torque_reply", sdn, torque_nm)

    def torque_ack(self, sdn: int) -> can.Message:
        """Module ``sdn`` acknowledges a torque command."""
        return self._encode("torque_ack", sdn)

    def oscillator_state(
        self,
        sdn: int,
        phase_cycles: tuple[float, float],
        amplitude: tuple[float, float],
        sync: int,
        stamp_s: float | None,
    ) -> can.Message:
        """Module ``sdn``'s two oscillators (left, right): their phases in cycles (taken
        modulo 1) and their amplitudes, as they were ``stamp_s`` s after the drive broadcast
        of seq ``sync`` (modulo `syncs`) came; ``stamp_s`` None or beyond the stamp's range
        sends its top count, "no broadcast to count from". For its neighbours' coupling
        (and the head's log). Refused when the DBC has no such message."""
        self._require("oscillator_state", "the modules running a CPG send")
        left, right = phase_cycles
        low, high = self.value_range("oscillator_state", 4)
        stamp = high if stamp_s is None or not low <= stamp_s < high else stamp_s
        extra = (right, *amplitude, stamp)
        return self._encode("oscillator_state", sdn, left, sequence=sync % self.syncs, extra=extra)

    def stamp_of(self, frame: Frame) -> float | None:
        """An oscillator frame's stamp (s after its sync broadcast), None for "no broadcast
        to count from"."""
        stamp = frame.extra[3]
        return None if stamp >= self.value_range("oscillator_state", 4)[1] else stamp

    def _require(self, kind: str, who: str) -> None:
        if kind not in self._specs:
            raise InputError(
                f"the DBC has no message {LAYOUTS[kind].message!r}, which {who}: add it "
                "(docs/robot-protocol.md) or run --architecture head."
            )

    def decode(self, message: can.Message) -> Frame | None:
        """The frame ``message`` carries, or None (counted in ``rejected`` under one of
        `REASONS`, and logged at debug level) when it is not one this codec accepts."""
        if message.is_error_frame:
            return self._reject("error frame", message)
        if message.is_remote_frame:
            return self._reject("remote frame", message)
        if message.is_extended_id:
            return self._reject("extended id", message)
        spec = self._by_id.get(message.arbitration_id)
        if spec is None:
            return self._reject("unknown id", message)
        if len(message.data) != spec.message.length:
            return self._reject("wrong length", message)
        values = spec.message.decode(bytes(message.data), decode_choices=False)
        layout = spec.layout
        if not all(low <= values[s] <= high for s, (low, high) in spec.ranges.items()):
            return self._reject("out of range", message)
        module = values[layout.address]
        if module not in (self._modules if layout.from_module else self._addresses):
            return self._reject("out of range", message)
        physical = tuple(
            values[signal] / scale
            for (signal, _, _), scale in zip(layout.values, spec.scales, strict=True)
        )
        return Frame(
            spec.kind,
            int(module),
            physical[0] if physical else None,
            None if layout.flag is None else bool(values[layout.flag]),
            None if layout.sequence is None else int(values[layout.sequence]),
            physical[1:],
        )

    def _reject(self, reason: str, message: can.Message) -> None:
        self.rejected[reason] += 1
        _log.debug(
            "rejected CAN frame (%s): id 0x%03X, data [%s]",
            reason,
            message.arbitration_id,
            bytes(message.data).hex(" "),
        )

    def _encode(
        self,
        kind: str,
        module: int,
        value: float | None = None,
        flag: bool | None = None,
        sequence: int | None = None,
        extra: tuple[float, ...] = (),
    ) -> can.Message:
        spec = self._specs[kind]
        layout = spec.layout
        allowed = self._modules if layout.from_module else self._addresses
        if isinstance(module, bool) or not isinstance(module, int) or module not in allowed:
            also = "" if layout.from_module else f" or the broadcast address {self.broadcast}"
            raise InputError(
                f"{kind}: {layout.address} = {module!r} is not a configured module id "
                f"({', '.join(map(str, self.module_ids))}){also}."
            )
        # Signals this project does not use (a lab's DBC may have some) keep their initial value.
        raw = {s.name: s.raw_initial or 0 for s in spec.message.signals}
        raw[layout.address] = self._raw(spec, layout.address, module)
        if layout.flag is not None:
            raw[layout.flag] = self._raw(spec, layout.flag, 1 if flag else 0)
        given = (() if layout.value is None else (value,)) + tuple(extra)
        for index, number in enumerate(given):
            raw[layout.values[index][0]] = self._value_raw(spec, index, number)
        if layout.sequence is not None:
            low, high = spec.ranges[layout.sequence]
            if isinstance(sequence, bool) or not isinstance(sequence, int):
                raise InputError(
                    f"{kind}: {layout.sequence} must be a whole number, got {sequence!r}."
                )
            if not low <= sequence <= high:
                raise InputError(
                    f"{kind}: {layout.sequence} = {sequence} does not fit "
                    f"{layout.message}.{layout.sequence}, which holds {low:g}..{high:g}."
                )
            raw[layout.sequence] = self._raw(spec, layout.sequence, sequence)
        data = spec.message.encode(raw, scaling=False, strict=False)
        return can.Message(arbitration_id=spec.message.frame_id, data=data, is_extended_id=False)

    @staticmethod
    def _raw(spec: _Spec, name: str, counts: float) -> int | float:
        return spec.message.get_signal_by_name(name).conversion.numeric_scaled_to_raw(counts)

    def _value_raw(self, spec: _Spec, index: int, value: float) -> int | float:
        signal_name, _, unit = spec.layout.values[index]
        scale = spec.scales[index]
        signal = spec.message.get_signal_by_name(signal_name)
        low, high = spec.ranges[signal_name]
        value = float(value)
        if math.isfinite(value):
            if spec.wraps[index]:  # a phase: its whole range is one cycle
                return self._raw(spec, signal_name, round((value % 1.0) * scale) % int(scale))
            raw = signal.conversion.numeric_scaled_to_raw(value * scale)
            if low <= signal.conversion.raw_to_scaled(raw, False) <= high:
                return raw
        layout = spec.layout
        counts = (
            f"protocol.{layout.scale} = {scale:g}"
            if isinstance(layout.scale, str) and index == 0
            else f"{scale:g} counts per unit"
        )
        unit = f" {unit}" if unit else ""
        raise InputError(
            f"{spec.kind}: {signal_name} = {value!r}{unit} does not fit "
            f"{layout.message}.{signal_name}, which holds {low / scale:.6g}.."
            f"{high / scale:.6g}{unit} ({low:g}..{high:g} counts at {counts})."
        )
