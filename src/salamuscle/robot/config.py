"""The robot's configuration: which CAN bus, which frame layout and scales, which modules.

A TOML file of three tables (the packaged default is ``data/robot.toml``;
docs/robot-protocol.md lists every key and its checks):

    [bus]       interface, channel, bitrate
    [protocol]  dbc, broadcast, angle_counts_per_rad, speed_counts_per_rad_s,
                torque_counts_per_nm
    [robot]     module_ids

The dataclasses check themselves when made, so a configuration built in Python, e.g.
``RobotConfig.default().with_bus(interface="socketcan", channel="can0")``, is validated
like a file: bad input is an InputError in one sentence naming the key, the value and what
is allowed (`load_robot_config` puts the file's name in front).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import can
from cantools.database.can import Database

from salamuscle.base import tomlfile
from salamuscle.base.errors import InputError
from salamuscle.robot.protocol import BUILTIN, LAYOUTS, read_dbc, signal_range

DEFAULT_FILE = "robot.toml"
MAX_ADDRESS = 31  # addresses are 5 bits wide (thesis 5.3.4: the broadcast is 0x1F)
# Module ids leave 0 and 31 free: 31 is the thesis' broadcast, 0 a common reserved address.
MODULE_IDS = range(1, MAX_ADDRESS)
_SCALE_UNITS = {x.scale: x.unit for x in LAYOUTS.values() if isinstance(x.scale, str)}


def _not_integer(value) -> bool:
    return isinstance(value, bool) or not isinstance(value, int)


@dataclass(frozen=True)
class BusConfig:
    """The CAN bus python-can opens: ``interface`` (a python-can interface name: socketcan,
    pcan, kvaser, slcan, virtual, ...), ``channel`` (that interface's channel, e.g. 'can0')
    and ``bitrate`` (bit/s)."""

    interface: str
    channel: str
    bitrate: int

    def __post_init__(self) -> None:
        interfaces = sorted(can.interfaces.VALID_INTERFACES)
        if not isinstance(self.interface, str) or self.interface not in interfaces:
            raise InputError(
                f"bus.interface must be a python-can interface ({', '.join(interfaces)}), "
                f"got {self.interface!r}."
            )
        if not isinstance(self.channel, str) or not self.channel.strip():
            raise InputError(
                "bus.channel must be a non-empty string naming the interface's channel "
                f"(such as 'can0'), got {self.channel!r}."
            )
        if _not_integer(self.bitrate) or self.bitrate <= 0:
            raise InputError(
                f"bus.bitrate must be a positive integer (bit/s), got {self.bitrate!r}."
            )


@dataclass(frozen=True)
class ProtocolConfig:
    """How frames are laid out and scaled: ``dbc`` ('builtin', or the path of a DBC file
    with the messages and signals of `protocol.LAYOUTS`), the ``broadcast`` address
    (0..31) and, for each value, its counts per physical unit. ``database`` is the DBC,
    read and checked once, when the configuration is made."""

    dbc: str | Path
    broadcast: int
    angle_counts_per_rad: float
    speed_counts_per_rad_s: float
    torque_counts_per_nm: float
    database: Database = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.dbc, str | Path) or self.dbc == "":
            raise InputError(
                f"protocol.dbc must be {BUILTIN!r} or the path of a DBC file, got {self.dbc!r}."
            )
        if self.dbc != BUILTIN:
            object.__setattr__(self, "dbc", Path(self.dbc))
        if _not_integer(self.broadcast) or not 0 <= self.broadcast <= MAX_ADDRESS:
            raise InputError(
                f"protocol.broadcast must be an integer 0..{MAX_ADDRESS} (a 5-bit address; "
                f"the thesis' firmware uses 0x1F = 31), got {self.broadcast!r}."
            )
        for name, unit in _SCALE_UNITS.items():
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not (math.isfinite(value) and value > 0)
            ):
                raise InputError(
                    f"protocol.{name} must be a positive number (counts per {unit}), got {value!r}."
                )
            object.__setattr__(self, name, float(value))
        try:
            database = read_dbc(self.dbc)
        except InputError as exc:
            raise InputError(f"protocol.dbc: {exc}") from None
        object.__setattr__(self, "database", database)
        what = f"protocol.broadcast = {self.broadcast}"
        _check_fits(self.dbc, database, what, self.broadcast, broadcast=True)


@dataclass(frozen=True)
class RobotConfig:
    """What the robot's controller and emulated modules need to talk on the bus: ``bus``,
    ``protocol``, and ``module_ids`` (the TOML's [robot] table; a list is kept as a tuple):
    joint j (1-based, from the head) is driven by module ``module_ids[j - 1]``."""

    bus: BusConfig
    protocol: ProtocolConfig
    module_ids: tuple[int, ...]

    def __post_init__(self) -> None:
        ids = self.module_ids
        if not isinstance(ids, list | tuple) or not ids:
            raise InputError(
                "robot.module_ids must be a non-empty list of module ids (integers "
                f"{MODULE_IDS.start}..{MODULE_IDS.stop - 1}), got {ids!r}."
            )
        broadcast = self.protocol.broadcast
        for i, module in enumerate(ids):
            if _not_integer(module) or module not in MODULE_IDS:
                raise InputError(
                    f"robot.module_ids: {module!r} is not a module id; allowed: integers "
                    f"{MODULE_IDS.start}..{MODULE_IDS.stop - 1}."
                )
            if module == broadcast:
                raise InputError(
                    f"robot.module_ids: module {module} is the broadcast address "
                    f"(protocol.broadcast = {broadcast}); give the module another id."
                )
            if module in ids[:i]:
                raise InputError(
                    f"robot.module_ids lists module {module} twice; each joint needs a "
                    "module of its own."
                )
            what = f"robot.module_ids: module {module}"
            _check_fits(self.protocol.dbc, self.protocol.database, what, module)
        object.__setattr__(self, "module_ids", tuple(ids))

    @classmethod
    def default(cls) -> RobotConfig:
        """The packaged default configuration (data/robot.toml)."""
        return load_robot_config()

    def with_bus(
        self,
        *,
        interface: str | None = None,
        channel: str | None = None,
        bitrate: int | None = None,
    ) -> RobotConfig:
        """This configuration with the given bus settings (None: keep), validated anew."""
        bus = _replace(self.bus, interface=interface, channel=channel, bitrate=bitrate)
        return dataclasses.replace(self, bus=bus)

    def with_protocol(
        self,
        *,
        dbc: str | Path | None = None,
        broadcast: int | None = None,
        angle_counts_per_rad: float | None = None,
        speed_counts_per_rad_s: float | None = None,
        torque_counts_per_nm: float | None = None,
    ) -> RobotConfig:
        """This configuration with the given protocol settings (None: keep; a relative
        ``dbc`` is taken from the working folder), validated anew."""
        protocol = _replace(
            self.protocol,
            dbc=dbc,
            broadcast=broadcast,
            angle_counts_per_rad=angle_counts_per_rad,
            speed_counts_per_rad_s=speed_counts_per_rad_s,
            torque_counts_per_nm=torque_counts_per_nm,
        )
        return dataclasses.replace(self, protocol=protocol)


def _replace(config, **changes):
    return dataclasses.replace(config, **{k: v for k, v in changes.items() if v is not None})


def _check_fits(
    dbc: str | Path, database: Database, what: str, address: int, broadcast: bool = False
) -> None:
    """Refuse an address that a module-id signal of ``database`` (read from ``dbc``) cannot
    carry: the broadcast goes in dst signals only, a module id in dst and sdn alike."""
    for layout in LAYOUTS.values():
        if broadcast and layout.from_module:
            continue
        if layout.optional and layout.message not in {m.name for m in database.messages}:
            continue
        message = database.get_message_by_name(layout.message)
        low, high = signal_range(message.get_signal_by_name(layout.address))
        if not low <= address <= high:
            raise InputError(
                f"{what} does not fit {layout.message}.{layout.address}, which holds "
                f"{low:g}..{high:g} in protocol.dbc = {str(dbc)!r}."
            )


SECTIONS = {
    "bus": {f.name for f in dataclasses.fields(BusConfig)},
    "protocol": {f.name for f in dataclasses.fields(ProtocolConfig) if f.init},
    "robot": {"module_ids"},
}


def load_robot_config(path: str | Path | None = None) -> RobotConfig:
    """The robot configuration in the TOML file ``path`` (None: the packaged default); a
    relative ``protocol.dbc`` is taken relative to the file's folder."""
    if path is None:
        resource = resources.files("salamuscle.robot").joinpath("data", DEFAULT_FILE)
        with resources.as_file(resource) as default:
            return load_robot_config(default)
    where = str(path)
    data = tomlfile.load(path)
    tomlfile.check_keys(where, data, set(SECTIONS), set(SECTIONS))
    for name, keys in SECTIONS.items():
        if not isinstance(data[name], dict):
            raise InputError(f"{where}: [{name}] must be a table, got {data[name]!r}.")
        tomlfile.check_keys(f"{where}: [{name}]", data[name], keys, keys)
    protocol = dict(data["protocol"])
    if isinstance(protocol["dbc"], str) and protocol["dbc"] not in (BUILTIN, ""):
        protocol["dbc"] = Path(path).parent / protocol["dbc"]
    try:
        return RobotConfig(
            BusConfig(**data["bus"]), ProtocolConfig(**protocol), data["robot"]["module_ids"]
        )
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
