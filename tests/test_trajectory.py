"""server.trajectory on synthetic paths: the paper's measure (lateral deviation when the
robot has advanced 2 m along its line), heading change, speed, did-not-arrive."""

from __future__ import annotations

import math

import numpy as np
import pytest

from server.trajectory import (
    Odometry,
    deviation_at_distance,
    evaluate_path,
    heading_change_deg,
    mean_speed_m_s,
    to_line_frame,
)


def _poses(x, y, yaw=None, roll=None) -> np.ndarray:
    poses = np.zeros((len(x), 6))
    poses[:, 0], poses[:, 1] = x, y
    if yaw is not None:
        poses[:, 5] = yaw
    if roll is not None:
        poses[:, 3] = roll
    return poses


def test_line_frame_rotates_into_the_heading():
    along, lateral = to_line_frame([[1.0, 1.0], [0.0, 2.0]], (0.0, 1.0), math.pi / 2)
    assert along == pytest.approx([0.0, 1.0])
    assert lateral == pytest.approx([-1.0, 0.0])  # (1, 1) lies to the right of a line heading +y


def test_deviation_is_interpolated_at_the_distance():
    along = np.array([0.0, 1.0, 1.9, 2.1, 3.0])
    lateral = np.array([0.0, 0.1, 0.2, 0.4, 1.0])
    assert deviation_at_distance(along, lateral, 2.0) == pytest.approx(0.3)
    assert deviation_at_distance(along, lateral, 3.5) is None


def test_heading_change_unwraps_past_pi():
    yaw = np.array([3.0, 3.1, -3.1, -3.0])  # turning left through ±π
    assert heading_change_deg(yaw) == pytest.approx(math.degrees(2 * math.pi - 6.0))


def test_mean_speed():
    assert mean_speed_m_s([0.0, 10.0], [0.5, 1.5]) == pytest.approx(0.1)
    assert mean_speed_m_s([0.0], [0.0]) == 0.0


def test_a_left_arc_arrives_with_a_left_deviation():
    # Circle of radius 4 m turning left: after 2 m along x, y = 4 - sqrt(16 - 4).
    t = np.linspace(0.0, 60.0, 3001)
    phi = 0.01 * t  # rad, 4 m radius at 0.04 m/s
    poses = _poses(4 * np.sin(phi), 4 * (1 - np.cos(phi)), yaw=phi)
    res = evaluate_path(t, poses, distance_m=2.0)
    assert res.arrived and res.outcome == "arrived"
    assert res.lateral_deviation_m == pytest.approx(4 - math.sqrt(12), abs=1e-3)
    assert res.heading_change_deg == pytest.approx(30.0, abs=0.1)  # asin(2/4) = 30°
    assert res.time_s == pytest.approx(100 * math.asin(0.5), abs=0.05)
    assert res.mean_speed_m_s == pytest.approx(2.0 / res.time_s)


def test_line_heading_can_differ_from_the_robots():
    # Walking straight but 5° off the tape: the deviation is the misalignment's.
    heading = math.radians(5.0)
    t = np.linspace(0.0, 50.0, 1001)
    s = 0.05 * t
    res = evaluate_path(t, _poses(s * math.cos(heading), s * math.sin(heading), yaw=heading), heading_rad=0.0)
    assert res.arrived
    assert res.lateral_deviation_m == pytest.approx(2.0 * math.tan(heading), abs=1e-3)


def test_a_robot_that_circles_stalls_and_does_not_arrive():
    t = np.linspace(0.0, 200.0, 4001)
    phi = 0.05 * t  # 1 m radius: never gets 2 m along the line
    res = evaluate_path(t, _poses(np.sin(phi), 1 - np.cos(phi), yaw=phi))
    assert not res.arrived and res.outcome == "stalled"
    assert res.lateral_deviation_m is None
    assert res.time_s < 200.0


def test_a_robot_that_tips_over_fell():
    t = np.linspace(0.0, 20.0, 401)
    roll = np.where(t > 10.0, math.radians(80.0), 0.0)
    res = evaluate_path(t, _poses(0.01 * t, 0 * t, roll=roll))
    assert res.outcome == "fell" and not res.arrived
    assert res.time_s == pytest.approx(10.05, abs=0.06)


def test_slow_progress_short_of_the_distance_times_out():
    t = np.linspace(0.0, 30.0, 601)
    res = evaluate_path(t, _poses(0.01 * t, 0 * t))
    assert res.outcome == "timeout" and not res.arrived
    assert res.distance_m == pytest.approx(0.3)


def test_incremental_odometry_matches_the_whole_path():
    t = np.linspace(0.0, 80.0, 1601)
    phi = -0.004 * t  # gentle right turn
    poses = _poses(10 * np.sin(-phi), -10 * (1 - np.cos(phi)), yaw=phi)
    poses[:, :2] += [3.0, -1.0]  # the line starts where the robot is at reset
    odo = Odometry(2.0)
    odo.reset(poses[0], t[0])
    for ti, p in zip(t[1:], poses[1:]):
        odo.update(ti, p)
        if odo.arrived:
            break
    whole = evaluate_path(t, poses)
    assert odo.arrived and odo.deviation_at_target_m == pytest.approx(whole.lateral_deviation_m)
    assert odo.deviation_at_target_m < 0  # right = negative
    assert odo.heading_change_deg < 0
    assert odo.to_dict()["outcome"] == "arrived"


def test_odometry_ignores_a_missing_or_broken_pose():
    odo = Odometry()
    odo.reset(np.zeros(6))
    odo.update(1.0, np.array([np.nan, 0, 0, 0, 0, 0]))
    odo.update(2.0, np.zeros(3))
    assert odo.distance_m == 0.0 and odo.outcome == "walking"
