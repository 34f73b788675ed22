"""Warming the controller up before the robot walks on it (amosii.md §10).

The first τL updates after a (re)start the left legs have no signal yet, and the P = 4
orbit needs about 800 updates to become exactly periodic: run that offline, so every leg
starts from a consistent phase. Shared by the experiments' trials and the live session.
"""

from __future__ import annotations

from controller import LocomotionController

#: Updates run offline before walking: past τL = 90 and the ~800 the P = 4 orbit converges in.
WARMUP_UPDATES = 1200


def warm_up(ctrl: LocomotionController, updates: int = WARMUP_UPDATES) -> None:
    """Step ``ctrl`` ``updates`` times, discarding the commands."""
    for _ in range(updates):
        ctrl.step()
