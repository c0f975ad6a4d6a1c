"""The bus protocol: frames checked byte by byte against the layout written down in
docs/robot-protocol.md, round trips over each signal's whole range, malformed frames
refused and counted, and a lab's DBC found by names."""

import logging
import math
from importlib import resources

import can
import pytest
from hypothesis import given
from hypothesis import strategies as st

from salamuscle.base.errors import InputError
from salamuscle.robot.codec import REASONS, Codec, Frame
from salamuscle.robot.config import RobotConfig

CONFIG = RobotConfig.default()
CODEC = Codec(CONFIG)  # for tests that do not read its counters
MODULES = (1, 2, 3, 4, 5, 6, 7, 8)
BROADCAST = 0x1F
# The default scales, written out here rather than read from the configuration.
ANGLE = 65536 / (2 * math.pi)  # counts per rad
SPEED = 1000.0  # counts per rad/s
TORQUE = 1000.0  # counts per N*m
LIMIT = 32767  # counts: the 16-bit value signals leave -32768 unused


def message(arbitration_id: int, data: str, extended: bool = False) -> can.Message:
    # python-can's default is an extended id; the robot's frames are standard.
    return can.Message(
        arbitration_id=arbitration_id, data=bytes.fromhex(data), is_extended_id=extended
    )


# (frame made by the codec, its id, its bytes by hand, what decoding it gives)
HAND_FRAMES = [
    # The cycle number in the second byte.
    (CODEC.position_request(3), 0x010, "03 00", Frame("position_request", 3, sequence=0)),
    (
        CODEC.position_request(BROADCAST, 7),
        0x010,
        "1f 07",
        Frame("position_request", 31, sequence=7),
    ),
    # -2 counts is 0xFFFE, little-endian after the sdn byte, then the cycle number.
    (
        CODEC.position_reply(3, -2 / ANGLE),
        0x011,
        "03 fe ff 00",
        Frame("position_reply", 3, -2 / ANGLE, sequence=0),
    ),
    # 1 rad is 10430.378 counts, rounded to 10430 = 0x28BE; cycle 200 is 0xC8.
    (
        CODEC.position_reply(8, 1.0, 200),
        0x011,
        "08 be 28 c8",
        Frame("position_reply", 8, 10430 / ANGLE, sequence=200),
    ),
    (CODEC.speed_request(8), 0x012, "08", Frame("speed_request", 8)),
    (CODEC.speed_reply(5, 0.3), 0x013, "05 2c 01", Frame("speed_reply", 5, 0.3)),
    (CODEC.torque_request(1), 0x014, "01", Frame("torque_request", 1)),
    (CODEC.torque_reply(7, -1.0), 0x015, "07 18 fc", Frame("torque_reply", 7, -1.0)),
    # dst in bits 0-4, ack in bit 5: 0x02 | 0x20.
    (
        CODEC.torque_command(2, 1.5, ack=True),
        0x020,
        "22 dc 05",
        Frame("torque_command", 2, 1.5, ack=True),
    ),
    (
        CODEC.torque_command(2, -32.767, ack=False),
        0x020,
        "02 01 80",
        Frame("torque_command", 2, -32.767, ack=False),
    ),
    (CODEC.torque_ack(4), 0x021, "04", Frame("torque_ack", 4)),
]


@pytest.mark.parametrize(
    ("frame", "arbitration_id", "data", "decoded"),
    HAND_FRAMES,
    ids=[f"{row[3].kind}-{row[2]}" for row in HAND_FRAMES],
)
def test_frames_have_the_documented_bytes(frame, arbitration_id, data, decoded):
    assert frame.arbitration_id == arbitration_id
    assert not frame.is_extended_id
    assert frame.dlc == len(frame.data)
    assert bytes(frame.data) == bytes.fromhex(data)
    value = None if decoded.value is None else pytest.approx(decoded.value, rel=1e-12)
    expected = Frame(decoded.kind, decoded.module, value, decoded.ack, decoded.sequence)
    assert Codec(CONFIG).decode(message(arbitration_id, data)) == expected


VALUE_ENCODERS = [
    ("position_reply", CODEC.position_reply, ANGLE, MODULES),
    ("speed_reply", CODEC.speed_reply, SPEED, MODULES),
    ("torque_reply", CODEC.torque_reply, TORQUE, MODULES),
    (
        "torque_command",
        lambda m, v: CODEC.torque_command(m, v, ack=False),
        TORQUE,
        (*MODULES, BROADCAST),
    ),
]


@pytest.mark.parametrize(("kind", "encode", "scale", "modules"), VALUE_ENCODERS)
def test_values_round_trip_within_half_a_count(kind, encode, scale, modules):
    @given(st.sampled_from(modules), st.floats(-LIMIT / scale, LIMIT / scale))
    def check(module, value):
        frame = CODEC.decode(encode(module, value))
        assert frame.kind == kind and frame.module == module
        assert abs(frame.value - value) <= 0.5 / scale * (1 + 1e-9)

    check()


@given(
    st.sampled_from(["position_request", "speed_request", "torque_request"]),
    st.sampled_from((*MODULES, BROADCAST)),
)
def test_requests_round_trip_to_each_module_and_the_broadcast(kind, dst):
    sequence = 0 if kind == "position_request" else None
    assert CODEC.decode(getattr(CODEC, kind)(dst)) == Frame(kind, dst, sequence=sequence)


@given(st.sampled_from(MODULES), st.integers(0, 255))
def test_a_reply_carries_the_cycle_of_the_request_it_answers(module, cycle):
    assert CODEC.sequences == 256
    assert CODEC.decode(CODEC.position_request(module, cycle)).sequence == cycle
    assert CODEC.decode(CODEC.position_reply(module, 0.1, cycle)).sequence == cycle


@given(st.sampled_from((*MODULES, BROADCAST)), st.booleans(), st.sampled_from(MODULES))
def test_torque_commands_keep_their_ack_and_acks_their_sender(dst, ack, sdn):
    assert CODEC.decode(CODEC.torque_command(dst, 0.25, ack)).ack is ack
    assert CODEC.decode(CODEC.torque_ack(sdn)) == Frame("torque_ack", sdn)


@pytest.mark.parametrize(
    ("encode", "words"),
    [
        (lambda: CODEC.torque_command(1, 32.768, False), ["torque = 32.768 N*m", "..32.767 N*m"]),
        (lambda: CODEC.position_reply(1, math.pi), ["position", "rad", "angle_counts_per_rad"]),
        (lambda: CODEC.speed_reply(1, math.nan), ["speed = nan rad/s"]),
        (lambda: CODEC.position_request(9), ["dst = 9", "1, 2, 3", "broadcast address 31"]),
        (lambda: CODEC.position_reply(BROADCAST, 0.0), ["sdn = 31 is not a configured module"]),
        (lambda: CODEC.torque_ack(True), ["sdn = True"]),
    ],
)
def test_values_and_modules_that_do_not_fit_are_refused(encode, words):
    with pytest.raises(InputError) as error:
        encode()
    for word in words:
        assert word in str(error.value)


MALFORMED = [
    ("unknown id", message(0x100, "03")),
    ("unknown id", message(0x016, "03 00 00")),
    ("wrong length", message(0x011, "03 fe ff")),  # a reply without its cycle number
    ("wrong length", message(0x011, "03 fe ff 00 00")),
    ("wrong length", message(0x010, "03")),
    ("extended id", message(0x011, "03 fe ff 00", extended=True)),
    ("remote frame", can.Message(arbitration_id=0x010, is_remote_frame=True, dlc=2)),
    ("error frame", can.Message(is_error_frame=True)),
    ("out of range", message(0x011, "09 00 00 00")),  # module 9 is not configured
    ("out of range", message(0x010, "09 00")),
    ("out of range", message(0x011, "1f 00 00 00")),  # the broadcast address never replies
    ("out of range", message(0x011, "00 00 00 00")),  # sdn below the DBC's minimum
    ("out of range", message(0x011, "03 00 80 00")),  # -32768, outside the value's range
    ("out of range", message(0x020, "22 00 80")),
]


@pytest.mark.parametrize(("reason", "frame"), MALFORMED, ids=[r for r, _ in MALFORMED])
def test_malformed_frames_are_counted_by_reason(reason, frame, caplog):
    codec = Codec(CONFIG)
    with caplog.at_level(logging.DEBUG, logger="salamuscle.robot"):
        assert codec.decode(frame) is None
    assert codec.rejected == {reason: 1}
    (record,) = caplog.records
    line = record.getMessage()
    assert reason in line and f"0x{frame.arbitration_id:03X}" in line
    assert bytes(frame.data).hex(" ") in line


FRAME_IDS = [0x010, 0x011, 0x012, 0x013, 0x014, 0x015, 0x020, 0x021]


@given(
    st.one_of(st.sampled_from(FRAME_IDS), st.integers(0, 0x1FFFFFFF)),
    st.booleans(),
    st.booleans(),
    st.booleans(),
    st.binary(max_size=8),
)
def test_decode_never_raises(arbitration_id, extended, remote, error, data):
    codec = Codec(CONFIG)
    frame = can.Message(
        arbitration_id=arbitration_id if extended else arbitration_id & 0x7FF,
        is_extended_id=extended,
        is_remote_frame=remote,
        is_error_frame=error,
        data=data,
    )
    decoded = codec.decode(frame)
    assert set(codec.rejected) <= set(REASONS)
    assert sum(codec.rejected.values()) == (decoded is None)
    if decoded is not None:
        assert decoded.module in (*MODULES, BROADCAST)


def shipped_dbc() -> str:
    dbc = resources.files("salamuscle.robot").joinpath("data", "salamander_modules.dbc")
    return dbc.read_text(encoding="utf-8")


def test_a_labs_dbc_is_read_by_message_and_signal_names(tmp_path):
    # Other ids, a longer reply with a status byte this project does not use.
    text = shipped_dbc().replace("BO_ 17 PositionReply: 4", "BO_ 273 PositionReply: 5")
    text = (
        text.replace(
            ' SG_ seq : 24|8@1+ (1,0) [0|255] "" Head\n',
            ' SG_ seq : 24|8@1+ (1,0) [0|255] "" Head\n'
            ' SG_ status : 32|8@1+ (1,0) [0|255] "" Head\n',
        )
        .replace("CM_ BO_ 17 ", "CM_ BO_ 273 ")
        .replace("CM_ SG_ 17 ", "CM_ SG_ 273 ")
    )
    (tmp_path / "lab.dbc").write_text(text, encoding="utf-8")
    codec = Codec(CONFIG.with_protocol(dbc=tmp_path / "lab.dbc"))
    frame = codec.position_reply(3, -2 / ANGLE, 9)
    assert frame.arbitration_id == 0x111 and bytes(frame.data) == bytes.fromhex("03 fe ff 09 00")
    decoded = codec.decode(message(0x111, "03 fe ff 09 07"))
    assert decoded == Frame("position_reply", 3, -2 / ANGLE, sequence=9)
    assert codec.decode(message(0x011, "03 fe ff 09")) is None
    assert codec.rejected == {"unknown id": 1}
