"""What the dashboard reads: drive, network and loop statistics in frames, the path since
reset (real app, real session loop, real PyBullet robot)."""

from __future__ import annotations

import math
import time

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.schemas import Frame, Trajectory
from server.session import PathTrace
from server.settings import Settings


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    settings = Settings(data_dir=tmp_path_factory.mktemp("data"), viser_port=None, speed=None, allowed_hosts=("testserver",))
    with TestClient(create_app(settings)) as c:
        yield c


def test_path_trace_keeps_the_whole_walk_evenly_thinned_within_its_bound():
    trace = PathTrace(max_points=100)
    for k in range(10_000):
        trace.add(float(k), 0.0)
    xs = [x for x, _ in trace.points]
    assert 50 <= len(xs) <= 100
    assert xs[0] == 0.0 and xs[-1] > 10_000 - 2 * trace.every_updates
    assert trace.every_updates == 128
    assert {b - a for a, b in zip(xs, xs[1:])} == {float(trace.every_updates)}


def test_frames_carry_drive_network_and_loop_statistics(client):
    assert client.put("/api/drive", json={"direction": "left"}).status_code == 200
    assert client.put("/api/network", json={"cpgs": 6}).status_code == 200
    client.post("/api/start")
    try:
        with client.websocket_connect("/ws") as ws:
            frame = Frame.model_validate(ws.receive_json())
        assert (frame.drive.value, frame.network, len(frame.cpgs)) == ("left", 6, 6)
        assert frame.loop.updates > 0 and frame.loop.target_hz is None
        assert "BJ_rad" in frame.sensors  # the simulator's backbone angle, passed through
    finally:
        client.post("/api/pause")
        client.put("/api/drive", json={"direction": "forward"})
        client.put("/api/network", json={"cpgs": 3})


def test_trajectory_is_the_path_since_reset(client):
    client.post("/api/reset")
    start = Trajectory.model_validate(client.get("/api/trajectory").json())
    assert len(start.points) == 1 and start.step == 0
    client.post("/api/start")
    deadline = time.monotonic() + 30
    while client.get("/api/state").json()["odometry"]["distance_m"] < 0.3 and time.monotonic() < deadline:
        time.sleep(0.05)
    client.post("/api/pause")
    state = client.get("/api/state").json()
    path = Trajectory.model_validate(client.get("/api/trajectory").json())
    assert path.step == state["step"] and len(path.points) >= state["step"] // path.every_updates
    assert path.points[0] == start.points[0]
    last = path.points[-1]
    assert math.dist(last, (state["pose"]["x"], state["pose"]["y"])) < 0.01 * path.every_updates
    assert math.dist(last, path.points[0]) > 0.25
    client.post("/api/reset")
    assert len(client.get("/api/trajectory").json()["points"]) == 1
