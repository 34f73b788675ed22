"""The robot protocol every backend implements (design.md: backends/).

A backend turns one vector of 19 motor commands (controller order, [-1, 1]) into one
controller update of the robot and returns what it measured. What a backend cannot
measure is ``None`` plus a flag, never invented.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np


class LegDamage(str, enum.Enum):
    """How a leg is broken (``PUT /api/legs/{leg}/damage``, docs/api.md "REST").

    ``ctr_locked``: the paper's damage (amosii.md §9), the CTr joint held at its stance angle
    while TC and FTi are still driven (the leg supports but cannot lift). ``lifted``: the leg
    held up off the ground. ``unpowered``: all three joints limp.
    """

    CTR_LOCKED = "ctr_locked"
    LIFTED = "lifted"
    UNPOWERED = "unpowered"


@dataclass
class Observation:
    """What one controller update measured. Arrays in controller order (controller.layout)."""

    t: float
    """Robot time since reset, s."""
    connected: bool = True
    joints: np.ndarray | None = None
    """18 measured leg joint angles, rad (URDF joint frame); None when not measured."""
    joints_measured: bool = False
    """False when ``joints`` holds commanded angles because the robot reports none."""
    contacts: np.ndarray | None = None
    """6 bools, foot on the ground (LEGS order)."""
    contact_forces_n: np.ndarray | None = None
    """6 normal forces, N; None when not measured."""
    foot_sensors: np.ndarray | None = None
    """6 foot-sensor values scaled to 0 (off ground) .. 1 (on ground)."""
    pose: np.ndarray | None = None
    """x, y, z, roll, pitch, yaw (m, rad; REP 103, world frame at reset); None when not measured."""
    sensors: dict[str, float] = field(default_factory=dict)
    """Further named sensor values (raw and scaled), backend specific."""


class Robot(Protocol):
    """A swappable robot: the simulator or the real AMOSII."""

    name: str
    control_dt_s: float
    """Robot time per controller update, s."""
    needs_stream: bool
    """True when the robot gives up its posture unless ``apply`` keeps coming (the MBoard's
    watchdog stands it): the session then sends the held commands while paused too."""

    def reset(self, seed: int | None = None) -> Observation:
        """Back to the standing posture at the origin; deterministic for a given seed."""

    def apply(self, commands: np.ndarray) -> Observation:
        """Send 19 commands (clipped, never NaN) and advance one controller update."""

    def set_damage(self, leg: str, mode: LegDamage | None) -> None:
        """Break (mode) or repair (None) a leg, live."""

    def close(self) -> None:
        """Release the robot (physics client, serial port)."""
