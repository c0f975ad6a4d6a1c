"""The robot configuration: the packaged default, one sentence for each bad value (in a
file and in Python alike), custom DBC files checked by message and signal names."""

import json
import math
import re
from importlib import resources

import pytest

from salamuscle.base.errors import InputError
from salamuscle.robot.config import RobotConfig, load_robot_config

DEFAULT = {
    "bus": {"interface": "virtual", "channel": "salamuscle", "bitrate": 1_000_000},
    "protocol": {
        "dbc": "builtin",
        "broadcast": 31,
        "angle_counts_per_rad": 65536 / (2 * math.pi),
        "speed_counts_per_rad_s": 1000.0,
        "torque_counts_per_nm": 1000.0,
    },
    "robot": {"module_ids": [1, 2, 3, 4, 5, 6, 7, 8]},
}


def write_toml(path, data: dict):
    """``data`` as TOML (JSON spells strings, numbers and lists the way TOML does)."""
    lines = [f"{k} = {json.dumps(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for section, table in data.items():
        if isinstance(table, dict):
            lines += [f"[{section}]", *(f"{k} = {json.dumps(v)}" for k, v in table.items())]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def changed(section: str, key: str, value) -> dict:
    """The default configuration with one key set (``value`` None: removed)."""
    data = json.loads(json.dumps(DEFAULT))
    if value is None:
        del data[section][key]
    else:
        data[section][key] = value
    return data


def shipped_dbc() -> str:
    dbc = resources.files("salamuscle.robot").joinpath("data", "salamander_modules.dbc")
    return dbc.read_text(encoding="utf-8")


def refusal(tmp_path, data: dict) -> str:
    path = write_toml(tmp_path / "robot.toml", data)
    with pytest.raises(InputError) as error:
        load_robot_config(path)
    message = str(error.value)
    assert message.startswith(f"{path}: ") and message.endswith(".")
    assert "\n" not in message
    return message


def test_the_packaged_default_loads_with_the_documented_values():
    config = load_robot_config()
    assert config == RobotConfig.default()
    assert (config.bus.interface, config.bus.channel, config.bus.bitrate) == (
        "virtual",
        "salamuscle",
        1_000_000,
    )
    protocol = config.protocol
    assert (protocol.dbc, protocol.broadcast) == ("builtin", 0x1F)
    assert protocol.angle_counts_per_rad == pytest.approx(65536 / (2 * math.pi), rel=1e-12)
    assert (protocol.speed_counts_per_rad_s, protocol.torque_counts_per_nm) == (1000.0, 1000.0)
    assert config.module_ids == (1, 2, 3, 4, 5, 6, 7, 8)


def test_a_file_equal_to_the_default_gives_the_default(tmp_path):
    assert load_robot_config(write_toml(tmp_path / "robot.toml", DEFAULT)) == RobotConfig.default()


@pytest.mark.parametrize(
    ("data", "words"),
    [
        ({**DEFAULT, "extra": {"x": 1}}, ["unknown key 'extra'", "allowed: bus, protocol, robot"]),
        ({k: v for k, v in DEFAULT.items() if k != "robot"}, ["missing key 'robot'"]),
        ({**DEFAULT, "bus": 3}, ["[bus] must be a table, got 3"]),
        (changed("bus", "speed", 1), ["[bus]: unknown key 'speed'", "bitrate, channel, interface"]),
        (changed("bus", "channel", None), ["[bus]: missing key 'channel'"]),
        (changed("protocol", "dbc", None), ["[protocol]: missing key 'dbc'"]),
        (changed("bus", "interface", "can0"), ["bus.interface", "got 'can0'", "socketcan"]),
        (changed("bus", "interface", 1), ["bus.interface", "got 1"]),
        (changed("bus", "channel", ""), ["bus.channel", "non-empty string", "got ''"]),
        (changed("bus", "channel", 0), ["bus.channel", "got 0"]),
        (changed("bus", "bitrate", 0), ["bus.bitrate must be a positive integer", "got 0"]),
        (changed("bus", "bitrate", -500), ["bus.bitrate", "got -500"]),
        (changed("bus", "bitrate", 1.5e6), ["bus.bitrate", "got 1500000.0"]),
        (changed("protocol", "broadcast", 32), ["protocol.broadcast", "0..31", "got 32"]),
        (changed("protocol", "broadcast", -1), ["protocol.broadcast", "got -1"]),
        (
            changed("protocol", "angle_counts_per_rad", 0),
            ["protocol.angle_counts_per_rad", "positive number", "rad", "got 0"],
        ),
        (
            changed("protocol", "speed_counts_per_rad_s", -1.0),
            ["protocol.speed_counts_per_rad_s", "rad/s", "got -1.0"],
        ),
        (
            changed("protocol", "torque_counts_per_nm", "1000"),
            ["protocol.torque_counts_per_nm", "N*m", "got '1000'"],
        ),
        (changed("protocol", "dbc", ""), ["protocol.dbc must be 'builtin' or the path"]),
        (changed("robot", "module_ids", [1, 2, 2]), ["robot.module_ids lists module 2 twice"]),
        (
            changed("robot", "module_ids", [1, 0]),
            ["robot.module_ids: 0 is not a module id", "1..30"],
        ),
        (changed("robot", "module_ids", [31]), ["robot.module_ids: 31 is not a module id"]),
        (changed("robot", "module_ids", [1, 2.0]), ["robot.module_ids: 2.0 is not"]),
        (
            changed("robot", "module_ids", []),
            ["robot.module_ids must be a non-empty list", "got []"],
        ),
        (changed("robot", "module_ids", 3), ["robot.module_ids must be", "got 3"]),
        (
            changed("protocol", "broadcast", 5),
            ["robot.module_ids: module 5 is the broadcast", "protocol.broadcast = 5"],
        ),
    ],
)
def test_each_bad_value_is_one_sentence_naming_key_value_and_what_is_allowed(tmp_path, data, words):
    message = refusal(tmp_path, data)
    assert ". " not in message  # one sentence
    for word in words:
        assert word in message


def test_python_overrides_are_checked_like_the_file(tmp_path):
    file_message = refusal(tmp_path, changed("bus", "bitrate", 0))
    with pytest.raises(InputError) as error:
        RobotConfig.default().with_bus(bitrate=0)
    assert file_message == f"{tmp_path / 'robot.toml'}: {error.value}"
    with pytest.raises(InputError, match=r"protocol\.broadcast"):
        RobotConfig.default().with_protocol(broadcast=40)


def test_overrides_replace_only_what_is_given():
    config = RobotConfig.default().with_bus(interface="socketcan", channel="can0", bitrate=None)
    assert (config.bus.interface, config.bus.channel, config.bus.bitrate) == (
        "socketcan",
        "can0",
        1_000_000,
    )
    assert config.protocol == RobotConfig.default().protocol
    assert config.with_protocol(torque_counts_per_nm=100).protocol.torque_counts_per_nm == 100.0


def test_a_relative_dbc_is_found_next_to_the_toml_file(tmp_path, monkeypatch):
    folder = tmp_path / "lab"
    folder.mkdir()
    (folder / "modules.dbc").write_text(shipped_dbc(), encoding="utf-8")
    path = write_toml(folder / "robot.toml", changed("protocol", "dbc", "modules.dbc"))
    monkeypatch.chdir(tmp_path)
    assert load_robot_config(path).protocol.dbc == folder / "modules.dbc"


def without_block(text: str, header: str) -> str:
    """``text`` without the DBC message block that starts with ``header``, nor its
    comments."""
    frame_id = header.split()[1]
    text = re.sub(rf"{re.escape(header)}.*?\n\n", "", text, flags=re.DOTALL)
    return re.sub(rf"CM_ (BO_|SG_) {frame_id} .*\n", "", text)


def dbc_refusal(tmp_path, text: str) -> str:
    (tmp_path / "custom.dbc").write_text(text, encoding="utf-8")
    message = refusal(tmp_path, changed("protocol", "dbc", "custom.dbc"))
    assert str(tmp_path / "custom.dbc") in message
    return message


def test_a_dbc_without_a_required_message_is_refused_naming_it(tmp_path):
    text = without_block(shipped_dbc(), "BO_ 17 PositionReply")
    assert "has no message 'PositionReply'" in dbc_refusal(tmp_path, text)


def test_a_dbc_without_a_required_signal_is_refused_naming_it(tmp_path):
    text = shipped_dbc().replace(
        ' SG_ sdn : 0|5@1+ (1,0) [1|30] "" Head\n SG_ position',
        ' SG_ sender : 0|5@1+ (1,0) [1|30] "" Head\n SG_ position',
    )
    text = text.replace("CM_ SG_ 17 sdn ", "CM_ SG_ 17 sender ")
    message = dbc_refusal(tmp_path, text)
    assert "message PositionReply has no signal 'sdn'; it needs sdn, position" in message


@pytest.mark.parametrize(
    ("old", "new", "words"),
    [
        (
            "BO_ 16 PositionRequest: 2",
            "BO_ 2147483664 PositionRequest: 2",
            ["PositionRequest must be a plain frame with a standard 11-bit id"],
        ),
        (
            "BO_ 18 SpeedRequest",
            "BO_ 16 SpeedRequest",
            ["PositionRequest and SpeedRequest share the id 0x010"],
        ),
        (
            "SG_ dst : 0|5@1+ (1,0) [0|31]",
            "SG_ dst : 0|4@1+ (1,0) [0|15]",
            ["protocol.broadcast = 31 does not fit PositionRequest.dst", "0..15"],
        ),
        (
            "SG_ sdn : 0|5@1+ (1,0) [1|30]",
            "SG_ sdn : 0|5@1+ (1,0) [1|6]",
            ["robot.module_ids: module 7 does not fit PositionReply.sdn", "1..6"],
        ),
        ("BO_ 16 PositionRequest: 2", "BO_ 16 PositionRequest 2", ["is not a valid DBC file"]),
    ],
)
def test_a_dbc_the_codec_could_not_use_is_refused(tmp_path, old, new, words):
    assert old in shipped_dbc()
    message = dbc_refusal(tmp_path, shipped_dbc().replace(old, new))
    for word in words:
        assert word in message


def test_an_unreadable_dbc_is_refused(tmp_path):
    message = refusal(tmp_path, changed("protocol", "dbc", "missing.dbc"))
    assert f"protocol.dbc: cannot read {tmp_path / 'missing.dbc'}: No such file" in message
