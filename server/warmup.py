"""Warming the controller up before the robot walks on it (amosii.md §10).

The first τL updates after a (re)start the left legs have no signal yet, and the chaos
control needs a few hundred updates to settle (P = 4, the slowest: periodic to about 1e-3
after 800 updates, to 1e-6 after 2100): run that offline, so every leg starts from a
consistent phase on a settled orbit. Shared by the experiments' trials and the live session.
"""

from __future__ import annotations

from controller import LocomotionController

#: Updates run offline before walking: well past τL = 90 and the P = 4 transient.
WARMUP_UPDATES = 1200


def warm_up(ctrl: LocomotionController, updates: int = WARMUP_UPDATES) -> None:
    """Step ``ctrl`` ``updates`` times, discarding the commands."""
    for _ in range(updates):
        ctrl.step()
