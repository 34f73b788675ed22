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
    session.submit(session.cmd_start()).result(10)
    deadline = time.monotonic() + timeout_s
    while (session.latest.odometry or {}).get("distance_m", 0.0) < distance_m and time.monotonic() < deadline:
        time.sleep(0.01)
    session.submit(session.cmd_pause()).result(10)
    return session.latest.odometry


def test_a_healthy_tripod_walks_its_first_metre_straight_after_start_up_and_reset(session):
    # Without the warm-up the left legs stand still for τL = 90 updates and the P = 4 orbit
    # is still converging: the robot turned 17-20 deg and drifted 0.46 m left in this metre
    # (straight after it: |heading| 1-5 deg, 0.03 m, with the seed-0 perturbation).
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
