"""The AMOSII MBoard serial protocol (version 2) as pure functions.

amosii.md §8: 57600 8N1; a 34-byte motor frame (0x01, 32 servo bytes, 0x00 sync); a sensor
request 0x02 0x00 answered by 33 bytes (32 sensor channels, 0x00 sync). One table below gives
every motor its channel and byte range; encoding and decoding both read it, so the driver
(``mboard.py``) and the board emulator (``mboard_emulator.py``) cannot disagree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controller.layout import CTR, LEG_CONTROLLER_NAMES, MOTOR_NAMES, N_MOTORS

# --- link (amosii.md §8) ----------------------------------------------------------------
BAUD_RATE = 57600
BITS_PER_BYTE_ON_WIRE = 10  # 8N1: start bit + 8 data bits + stop bit
N_CHANNELS = 32
MOTOR_FRAME_START = 0x01
SENSOR_REQUEST_START = 0x02
SYNC = 0x00
MOTOR_FRAME_LEN = 1 + N_CHANNELS + 1
SENSOR_REQUEST = bytes((SENSOR_REQUEST_START, SYNC))
SENSOR_REPLY_LEN = N_CHANNELS + 1
#: A channel that no motor drives stays at mid position.
UNUSED_CHANNEL_BYTE = 128
#: CTr commands are shifted by this before clipping (the real robot's mounting offset).
CTR_COMMAND_OFFSET = -0.1

#: Bytes one full update cycle puts on the wire: motor frame, sensor request, sensor reply.
BYTES_PER_CYCLE = MOTOR_FRAME_LEN + len(SENSOR_REQUEST) + SENSOR_REPLY_LEN
#: Full cycles per second the serial link itself allows.
LINK_CYCLES_PER_S = BAUD_RATE / BITS_PER_BYTE_ON_WIRE / BYTES_PER_CYCLE

#: motor -> (channel 1..32, byte at u = -1, byte at u = +1), amosii.md §8.
MOTOR_CHANNELS: dict[str, tuple[int, int, int]] = {
    "TR0": (22, 243, 6), "TR1": (26, 243, 6), "TR2": (12, 243, 6),
    "TL0": (21, 9, 243), "TL1": (29, 9, 243), "TL2": (11, 9, 243),
    "CR0": (23, 6, 250), "CR1": (30, 250, 6), "CR2": (13, 250, 6),
    "CL0": (19, 250, 6), "CL1": (28, 6, 250), "CL2": (9, 6, 250),
    "FR0": (24, 180, 10), "FR1": (25, 61, 241), "FR2": (14, 60, 243),
    "FL0": (20, 75, 245), "FL1": (27, 186, 7), "FL2": (10, 189, 6),
    "BJ": (1, 250, 1),
}
assert tuple(MOTOR_CHANNELS) == MOTOR_NAMES

# Column views of the table in controller order, for vectorised encoding.
_CHANNEL = np.array([MOTOR_CHANNELS[m][0] for m in MOTOR_NAMES])
_BYTE_AT_MIN = np.array([MOTOR_CHANNELS[m][1] for m in MOTOR_NAMES], dtype=float)
_BYTE_AT_MAX = np.array([MOTOR_CHANNELS[m][2] for m in MOTOR_NAMES], dtype=float)
_OFFSET = np.zeros(N_MOTORS)
_OFFSET[CTR] = CTR_COMMAND_OFFSET
# Every byte of a range lies in 1..255, so no servo byte can ever be the sync byte 0.
assert len(set(_CHANNEL)) == N_MOTORS and min(_CHANNEL) >= 1 and max(_CHANNEL) <= N_CHANNELS
assert min(_BYTE_AT_MIN.min(), _BYTE_AT_MAX.min()) >= 1 and max(_BYTE_AT_MIN.max(), _BYTE_AT_MAX.max()) <= 255


class NonFiniteCommand(ValueError):
    """A command vector held NaN or infinity; the board must never see it."""


class ReplyOutOfStep(ValueError):
    """A sensor reply was short or its last byte was not the sync byte: ask again."""


def servo_bytes(commands: np.ndarray) -> np.ndarray:
    """The 19 servo bytes (controller order) for 19 commands, amosii.md §8.

    CTr commands get the -0.1 offset, then every command is clipped to [-1, 1] and mapped
    linearly from the motor's min byte (u = -1) to its max byte (u = +1), truncated.
    Raises :class:`NonFiniteCommand` for NaN/inf and ValueError for a wrong shape.
    """
    u = np.asarray(commands, dtype=float)
    if u.shape != (N_MOTORS,):
        raise ValueError(f"commands: expected {N_MOTORS} values, got shape {u.shape}")
    if not np.all(np.isfinite(u)):
        bad = [MOTOR_NAMES[i] for i in np.flatnonzero(~np.isfinite(u))]
        raise NonFiniteCommand(f"commands: non-finite value for {', '.join(bad)}")
    u = np.clip(u + _OFFSET, -1.0, 1.0)
    return ((u + 1.0) / 2.0 * (_BYTE_AT_MAX - _BYTE_AT_MIN) + _BYTE_AT_MIN).astype(np.uint8)


def motor_frame(commands: np.ndarray) -> bytes:
    """The 34-byte motor frame for 19 commands: 0x01, channels 1..32, 0x00 (amosii.md §8)."""
    channels = np.full(N_CHANNELS, UNUSED_CHANNEL_BYTE, dtype=np.uint8)
    channels[_CHANNEL - 1] = servo_bytes(commands)
    return bytes((MOTOR_FRAME_START,)) + channels.tobytes() + bytes((SYNC,))


def commands_from_channels(channels: bytes | np.ndarray) -> np.ndarray:
    """The 19 commands a board receiving these 32 servo bytes was sent (inverse of
    :func:`servo_bytes` up to its one-byte quantisation; the CTr offset is taken back off,
    so a CTr command below -0.9 decodes as -0.9 because it was clipped there)."""
    b = np.frombuffer(bytes(channels), dtype=np.uint8)[_CHANNEL - 1].astype(float)
    u = 2.0 * (b - _BYTE_AT_MIN) / (_BYTE_AT_MAX - _BYTE_AT_MIN) - 1.0
    return u - _OFFSET


# --- sensors (amosii.md §8) -------------------------------------------------------------
#: sensor -> channel 1..32. Foot sensors are named by controller leg (R0 = RF ...).
SENSOR_CHANNELS: dict[str, int] = {
    "ultrasonic_fr": 1, "ultrasonic_fl": 2,
    "inclinometer_y": 7, "inclinometer_x": 8,
    "foot_R2": 9, "foot_L2": 10, "foot_R1": 11, "foot_L1": 12, "foot_R0": 13, "foot_L0": 14,
    "light_r": 15, "light_m": 23, "light_l": 32,
    "infrared_L2": 18, "infrared_L0": 25, "infrared_L1": 26,
    "infrared_R0": 27, "infrared_R1": 28, "infrared_R2": 30,
    "current": 29,
}
#: Foot-sensor channels in LEGS order (RF RM RH LF LM LH = R0 R1 R2 L0 L1 L2).
FOOT_CHANNELS = np.array([SENSOR_CHANNELS[f"foot_{leg}"] for leg in LEG_CONTROLLER_NAMES])
#: Foot-sensor raw value off the ground (a) and on it (b), LEGS order, amosii.md §8.
FOOT_RANGE_RAW: dict[str, tuple[int, int]] = {
    "R0": (15, 90), "R1": (60, 120), "R2": (30, 110),
    "L0": (40, 100), "L1": (30, 130), "L2": (40, 110),
}
_FOOT_OFF = np.array([FOOT_RANGE_RAW[leg][0] for leg in LEG_CONTROLLER_NAMES], dtype=float)
_FOOT_ON = np.array([FOOT_RANGE_RAW[leg][1] for leg in LEG_CONTROLLER_NAMES], dtype=float)
#: A foot counts as on the ground when its scaled sensor value reaches this.
FOOT_CONTACT_THRESHOLD = 0.5
#: Sensors whose raw byte is centred on level (inclinometers); the rest read from 0 up.
_CENTRED_SENSORS = frozenset({"inclinometer_x", "inclinometer_y"})


@dataclass(frozen=True)
class SensorReading:
    """One parsed sensor reply."""

    raw: np.ndarray
    """32 raw channel bytes, channel 1 first."""

    @property
    def foot(self) -> np.ndarray:
        """6 foot-sensor values scaled to 0 (off ground) .. 1 (on ground), LEGS order."""
        return foot_scaled(self.raw[FOOT_CHANNELS - 1])

    @property
    def contacts(self) -> np.ndarray:
        """6 bools: foot on the ground, LEGS order."""
        return self.foot >= FOOT_CONTACT_THRESHOLD

    def named(self) -> dict[str, float]:
        """Every named sensor raw (``<name>_raw``) and scaled (``<name>``).

        Feet are scaled by their (a, b) ranges (amosii.md §8). §8 gives no calibration for
        the others, so they are normalised without units: inclinometers to -1..1 around the
        mid byte 128, everything else to 0..1 of the byte range.
        """
        out: dict[str, float] = {}
        foot = dict(zip(LEG_CONTROLLER_NAMES, self.foot))
        for name, channel in SENSOR_CHANNELS.items():
            raw = int(self.raw[channel - 1])
            out[f"{name}_raw"] = float(raw)
            if name.startswith("foot_"):
                out[name] = float(foot[name[len("foot_"):]])
            elif name in _CENTRED_SENSORS:
                out[name] = (raw - UNUSED_CHANNEL_BYTE) / 127.0
            else:
                out[name] = raw / 255.0
        return out


def foot_scaled(raw: np.ndarray) -> np.ndarray:
    """Scale 6 raw foot bytes (LEGS order) to 0..1: (raw - a)/(b - a), clipped (amosii.md §8)."""
    return np.clip((np.asarray(raw, dtype=float) - _FOOT_OFF) / (_FOOT_ON - _FOOT_OFF), 0.0, 1.0)


def foot_raw_for(scaled: np.ndarray) -> np.ndarray:
    """Raw foot bytes (LEGS order) that scale to ``scaled`` (used by the emulator)."""
    return np.rint(_FOOT_OFF + np.asarray(scaled, dtype=float) * (_FOOT_ON - _FOOT_OFF))


def parse_sensor_reply(reply: bytes) -> SensorReading:
    """Parse a 33-byte sensor reply; raise :class:`ReplyOutOfStep` when it is short or its
    last byte is not the sync byte (amosii.md §8: then the driver asks again)."""
    if len(reply) != SENSOR_REPLY_LEN:
        raise ReplyOutOfStep(f"sensor reply: {len(reply)} of {SENSOR_REPLY_LEN} bytes")
    if reply[-1] != SYNC:
        raise ReplyOutOfStep(f"sensor reply: last byte 0x{reply[-1]:02x}, not the sync byte")
    return SensorReading(np.frombuffer(reply[:N_CHANNELS], dtype=np.uint8).copy())


def sensor_reply(raw: np.ndarray) -> bytes:
    """The 33-byte reply carrying 32 raw channel bytes (the board's side)."""
    channels = np.asarray(raw)
    if channels.shape != (N_CHANNELS,):
        raise ValueError(f"sensor channels: expected {N_CHANNELS}, got shape {channels.shape}")
    return np.clip(channels, 0, 255).astype(np.uint8).tobytes() + bytes((SYNC,))
