"""The MBoard wire protocol (amosii.md §8) byte by byte.

Expected bytes are written out from the §8 table by hand, independently of the module's table.
"""

from __future__ import annotations

import numpy as np
import pytest

from controller.layout import CTR, LEGS, MOTOR_NAMES, standing_commands
from server.backends.mboard_protocol import (
    BYTES_PER_CYCLE,
    LINK_CYCLES_PER_S,
    NonFiniteCommand,
    ReplyOutOfStep,
    commands_from_channels,
    foot_scaled,
    motor_frame,
    parse_sensor_reply,
    sensor_reply,
)

#: amosii.md §8, transcribed: motor -> channel.
SPEC_CHANNEL = {
    "TR0": 22, "TR1": 26, "TR2": 12, "TL0": 21, "TL1": 29, "TL2": 11,
    "CR0": 23, "CR1": 30, "CR2": 13, "CL0": 19, "CL1": 28, "CL2": 9,
    "FR0": 24, "FR1": 25, "FR2": 14, "FL0": 20, "FL1": 27, "FL2": 10, "BJ": 1,
}
#: Byte each motor gets at u = -1 (its "min"; CTr -1.1 clips to -1 too).
SPEC_AT_MINUS_ONE = {
    "TR0": 243, "TR1": 243, "TR2": 243, "TL0": 9, "TL1": 9, "TL2": 9,
    "CR0": 6, "CR1": 250, "CR2": 250, "CL0": 250, "CL1": 6, "CL2": 6,
    "FR0": 180, "FR1": 61, "FR2": 60, "FL0": 75, "FL1": 186, "FL2": 189, "BJ": 250,
}
#: Byte at u = +1: the "max", except CTr, which is sent 0.9 (the -0.1 offset):
#: int(0.95 * (max - min) + min) = 237 for 6 -> 250 and 18 for 250 -> 6.
SPEC_AT_PLUS_ONE = {
    "TR0": 6, "TR1": 6, "TR2": 6, "TL0": 243, "TL1": 243, "TL2": 243,
    "CR0": 237, "CR1": 18, "CR2": 18, "CL0": 18, "CL1": 237, "CL2": 237,
    "FR0": 10, "FR1": 241, "FR2": 243, "FL0": 245, "FL1": 7, "FL2": 6, "BJ": 1,
}


def channel_bytes(frame: bytes) -> dict[str, int]:
    return {m: frame[SPEC_CHANNEL[m]] for m in MOTOR_NAMES}


def test_frame_layout_start_sync_and_unused_channels():
    frame = motor_frame(standing_commands())
    assert len(frame) == 34
    assert frame[0] == 0x01 and frame[33] == 0x00
    unused = set(range(1, 33)) - set(SPEC_CHANNEL.values())
    assert len(unused) == 13
    assert all(frame[c] == 128 for c in unused)


@pytest.mark.parametrize("u, expected", [(-1.0, SPEC_AT_MINUS_ONE), (1.0, SPEC_AT_PLUS_ONE)])
def test_every_motor_min_and_max_byte_on_its_channel(u, expected):
    assert channel_bytes(motor_frame(np.full(19, u))) == expected


def test_ctr_offset_shifts_ctr_commands_only():
    frame = channel_bytes(motor_frame(np.zeros(19)))
    # u = 0 is the middle of the range for every motor but CTr, which is sent as -0.1.
    assert frame["TR0"] == int(0.5 * (6 - 243) + 243) == 124
    assert frame["BJ"] == 125
    assert frame["CR0"] == int(0.45 * (250 - 6) + 6) == 115
    assert frame["CR1"] == int(0.45 * (6 - 250) + 250) == 140
    # The offset comes before clipping: CTr reaches its max byte only from u = 1.1 on.
    assert channel_bytes(motor_frame(np.full(19, 1.1)))["CR0"] == 250


def test_out_of_range_commands_are_clipped():
    assert motor_frame(np.full(19, 7.0)) == motor_frame(np.where(np.isin(np.arange(19), np.r_[6:12]), 1.1, 1.0))
    assert motor_frame(np.full(19, -1e9)) == motor_frame(np.full(19, -1.0))


def test_no_servo_byte_is_ever_zero():
    rng = np.random.default_rng(1)
    for u in np.concatenate([rng.uniform(-1.5, 1.5, (2000, 19)), rng.choice([-1e6, -1.0, 1.0, 1e6], (200, 19))]):
        frame = motor_frame(u)
        assert 0 not in frame[1:33]


def test_non_finite_and_misshapen_commands_are_refused():
    u = standing_commands()
    u[7] = np.nan
    with pytest.raises(NonFiniteCommand, match="CR1"):
        motor_frame(u)
    u[7] = np.inf
    with pytest.raises(NonFiniteCommand):
        motor_frame(u)
    with pytest.raises(ValueError, match="19"):
        motor_frame(np.zeros(18))


def test_decoding_inverts_encoding_to_one_byte():
    rng = np.random.default_rng(2)
    span = np.array([abs(SPEC_AT_PLUS_ONE[m] - SPEC_AT_MINUS_ONE[m]) for m in MOTOR_NAMES], dtype=float)
    span[CTR] = 244.0  # both CTr directions span 6..250
    for _ in range(200):
        u = rng.uniform(-0.9, 0.9, 19)
        decoded = commands_from_channels(motor_frame(u)[1:33])
        assert np.all(np.abs(decoded - u) <= 2.0 / span + 1e-12)


def test_sensor_reply_parsing_by_channel():
    raw = bytes(range(1, 33))  # channel c carries the byte c
    reading = parse_sensor_reply(raw + b"\x00")
    assert reading.raw.tolist() == list(range(1, 33))
    named = reading.named()
    assert named["ultrasonic_fr_raw"] == 1 and named["inclinometer_x_raw"] == 8
    assert named["foot_R2_raw"] == 9 and named["foot_L0_raw"] == 14
    assert named["current_raw"] == 29 and named["light_l_raw"] == 32
    assert named["infrared_R2_raw"] == 30


@pytest.mark.parametrize("reply", [bytes(range(1, 34)), bytes(range(1, 33)), b"", bytes(40)])
def test_out_of_step_or_short_replies_are_rejected(reply):
    with pytest.raises(ReplyOutOfStep):
        parse_sensor_reply(reply)


def test_foot_scaling_endpoints_and_clipping():
    # (a, b) per leg in LEGS order RF RM RH LF LM LH = R0 R1 R2 L0 L1 L2 (amosii.md §8).
    a = np.array([15, 60, 30, 40, 30, 40])
    b = np.array([90, 120, 110, 100, 130, 110])
    assert np.allclose(foot_scaled(a), 0.0)
    assert np.allclose(foot_scaled(b), 1.0)
    assert np.allclose(foot_scaled((a + b) / 2), 0.5)
    assert np.allclose(foot_scaled(a - 10), 0.0)
    assert np.allclose(foot_scaled(b + 10), 1.0)


@pytest.mark.parametrize("leg, channel, on_ground_raw", [
    ("RF", 13, 90), ("RM", 11, 120), ("RH", 9, 110), ("LF", 14, 100), ("LM", 12, 130), ("LH", 10, 110),
])
def test_each_foot_channel_maps_to_its_leg(leg, channel, on_ground_raw):
    raw = np.full(32, 1)
    raw[channel - 1] = on_ground_raw
    reading = parse_sensor_reply(sensor_reply(raw))
    expected = np.array([name == leg for name in LEGS])
    assert reading.contacts.tolist() == expected.tolist()
    assert reading.foot[LEGS.index(leg)] == 1.0


def test_other_sensors_scaled():
    raw = np.full(32, 128)
    raw[0], raw[28] = 255, 51  # ultrasonic FR, current
    named = parse_sensor_reply(sensor_reply(raw)).named()
    assert named["inclinometer_x"] == 0.0 and named["inclinometer_y"] == 0.0
    assert named["ultrasonic_fr"] == 1.0
    assert named["current"] == pytest.approx(0.2)


def test_link_budget():
    # 34-byte frame + 2-byte request + 33-byte reply, 10 bits a byte at 57600 baud.
    assert BYTES_PER_CYCLE == 69
    assert LINK_CYCLES_PER_S == pytest.approx(57600 / 10 / 69)
    assert 83 < LINK_CYCLES_PER_S < 84
