"""The live session starts walking from a consistent phase (amosii.md §10), on a real
RobotSession driving the real PyBullet robot."""

from __future__ import annotations

import time

import numpy as np
import pytest

from server.schemas import Gait
from server.session import RobotSession
from server.settings import Settings


@pytest.fixture
def session(tmp_path):
    s = RobotSession(Settings(data_dir=tmp_path, viser_port=None, speed=None))
    s.start_loop()
    yield s
    s.stop_loop()


def walk(session: RobotSession, distance_m: float, timeout_s: float = 60.0) -> dict:
    """Walk until ``distance_m`` along the line; the odometry of the first update that got there.

    The unpaced loop runs on while this thread polls and pauses it, so the robot overshoots:
    every update's odometry is taken from a tap instead of reading it after the pause.
    """
    reached: list[dict] = []

    def tap(snapshot):
        odometry = snapshot.odometry or {}
        if snapshot.running and not reached and odometry.get("distance_m", 0.0) >= distance_m:
            reached.append(dict(odometry))

    session.add_tap(tap)
    try:
        session.submit(session.cmd_start()).result(10)
        deadline = time.monotonic() + timeout_s
        while not reached and time.monotonic() < deadline:
            time.sleep(0.01)
        session.submit(session.cmd_pause()).result(10)
    finally:
        session.remove_tap(tap)
    assert reached, f"did not walk {distance_m} m in {timeout_s} s"
    return reached[0]


def test_a_healthy_tripod_walks_its_first_metre_straight_after_start_up_and_reset(session):
    # Without the warm-up the left legs stand still for τL = 90 updates and the P = 4 orbit
    # is still converging: the robot turned 17-20 deg and drifted 0.46 m left in this metre
    # (with it, at 1 m: heading -6.4 / -4.5 deg, lateral -0.05 / +0.03 m, seed 0).
    session.submit(session.cmd_set_gait(Gait.TRIPOD)).result(10)
    for _ in range(2):  # from start-up (the gait change keeps its warm phase), then after a reset
        odometry = walk(session, 1.0)
        assert odometry["distance_m"] >= 1.0
        assert abs(odometry["heading_change_deg"]) < 8.0, odometry
        assert abs(odometry["lateral_deviation_m"]) < 0.12, odometry
        session.submit(session.cmd_reset()).result(30)
        assert session.latest.step == 0


def test_the_warm_up_leaves_every_leg_moving_from_the_first_update(session):
    motors_by_step = {}
    session.add_tap(lambda snapshot: motors_by_step.setdefault(snapshot.step, snapshot.motors))
    session.submit(session.cmd_start()).result(10)
    deadline = time.monotonic() + 10
    while 40 not in motors_by_step and time.monotonic() < deadline:
        time.sleep(0.01)
    session.submit(session.cmd_pause()).result(10)
    # Within the first τL = 90 updates: every leg's joints (TC, CTr, FTi blocks) move.
    first_40 = [motors_by_step[k][:18] for k in range(1, 41)]
    per_leg_range = (np.ptp(first_40, axis=0)).reshape(3, 6).max(axis=0)
    assert (per_leg_range > 0.1).all(), per_leg_range
