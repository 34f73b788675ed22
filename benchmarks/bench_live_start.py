"""Heading of the live session's healthy tripod after its first metre (amosii.md §10).

Runs a real :class:`~server.session.RobotSession` on the simulator, unpaced, from start-up
and again after a reset, and prints the heading change and lateral deviation from the
reset pose when the robot has walked ``--distance-m``. Run:

    python benchmarks/bench_live_start.py
"""

from __future__ import annotations

import argparse
import tempfile
import time

from server.schemas import Gait
from server.session import RobotSession
from server.settings import Settings


def walk_first_metre(session: RobotSession, distance_m: float, max_updates: int = 4000) -> dict:
    """Start the session's loop thread, wait until it walked ``distance_m``; its odometry then."""
    session.submit(session.cmd_start()).result(10)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        snapshot = session.latest
        if snapshot.odometry and snapshot.odometry["distance_m"] >= distance_m or snapshot.step >= max_updates:
            break
        time.sleep(0.01)
    session.submit(session.cmd_pause()).result(10)
    return {"step": snapshot.step, **snapshot.odometry}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--distance-m", type=float, default=1.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as data_dir:
        session = RobotSession(Settings(data_dir=data_dir, viser_port=None, speed=None, seed=args.seed))
        session.start_loop()
        try:
            session.submit(session.cmd_set_gait(Gait.TRIPOD)).result(10)
            session.submit(session.cmd_reset()).result(30)
            for label in ("after start-up + reset", "after a second reset"):
                o = walk_first_metre(session, args.distance_m)
                print(f"{label}: {o['distance_m']:.2f} m in {o['step']} updates, heading change "
                      f"{o['heading_change_deg']:+.1f} deg, lateral deviation {o['lateral_deviation_m']:+.3f} m")
                session.submit(session.cmd_reset()).result(30)
        finally:
            session.stop_loop()


if __name__ == "__main__":
    main()
