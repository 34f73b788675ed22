"""End to end: ``hexapod-cpg serve`` in a subprocess (real uvicorn, real PyBullet), REST in,
WebSocket telemetry out; the REST scripting example run against it (docs/api.md)."""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys
import time

import httpx
import pytest
import websockets

import numpy as np
from live_server import REPO, LiveServer, free_port, stalled_client


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with LiveServer(tmp_path_factory.mktemp("e2e"), "--speed", "4", viser=True) as s:
        yield s


async def _first_frame_where(ws_url: str, predicate, timeout_s: float) -> tuple[dict, float]:
    async with websockets.connect(ws_url) as ws:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            message = json.loads(await asyncio.wait_for(ws.recv(), deadline - time.monotonic()))
            if message["type"] == "frame" and predicate(message):
                return message, time.monotonic()
    raise AssertionError("no matching frame in time")


def test_rest_changes_appear_in_ws_telemetry_within_a_second(server):
    with server.client() as api:
        assert api.post("/api/start").status_code == 200
        t0 = time.monotonic()
        assert api.patch("/api/cpgs/1", json={"period": 6, "synchronized": False}).status_code == 200
        assert api.put("/api/legs/RM/damage", json={"mode": "unpowered"}).status_code == 200
        frame, seen = asyncio.run(_first_frame_where(
            server.ws_url,
            lambda f: f["cpgs"][1]["period"] == 6 and not f["cpgs"][1]["synchronized"] and f["legs"]["RM"] == "unpowered",
            timeout_s=1.0,
        ))
        assert seen - t0 < 1.0
        assert frame["running"] and len(frame["joints"]) == 18 and len(frame["contacts"]) == 6
        api.delete("/api/legs/RM/damage")


def test_frames_arrive_at_20_hz_or_more_beside_a_stalled_client(server):
    async def count(duration_s: float) -> int:
        async with websockets.connect(server.ws_url) as ws:
            await ws.recv()
            n, end = 0, time.monotonic() + duration_s
            while time.monotonic() < end:
                await asyncio.wait_for(ws.recv(), 1.0)
                n += 1
            return n

    stalled = stalled_client(server.port)  # shakes hands, never reads
    try:
        assert asyncio.run(count(2.0)) >= 40
        state = httpx.get(f"{server.url}/api/state").json()
        assert state["loop"]["errors"] == 0
    finally:
        stalled.close()


def test_viser_serves_the_3d_view(server):
    config = httpx.get(f"{server.url}/api/config").json()
    assert config["viser_port"] == server.viser_port
    page = httpx.get(f"http://127.0.0.1:{server.viser_port}/", timeout=5.0)
    assert page.status_code == 200 and "<html" in page.text.lower()


def test_fig10_rest_example_runs_against_the_server(server):
    out = subprocess.run(
        [sys.executable, "examples/fig10_rest.py", "--url", server.url, "--distance", "0.02", "--max-time", "20"],
        cwd=REPO, capture_output=True, text=True, timeout=120,
    )
    assert out.returncode == 0, out.stderr
    rows = [line.split() for line in out.stdout.splitlines()[1:]]
    assert [r[0] for r in rows] == ["4", "5", "6", "8"]
    state = httpx.get(f"{server.url}/api/state").json()
    # The script left the damage it applied repaired and the middle CPG synchronized at 8.
    assert all(leg["damage"] is None for leg in state["legs"].values())
    assert [c["period"] for c in state["cpgs"]] == [8, 8, 8]


def test_ctrl_c_stops_cleanly(tmp_path):
    s = LiveServer(tmp_path, viser=True).start()
    assert httpx.post(f"{s.url}/api/start").status_code == 200
    assert s.stop() == 0
    log = s.output()
    assert "Traceback" not in log, log
    # Both ports are free again: nothing leaked.
    import socket

    for port in (s.port, s.viser_port):
        with socket.socket() as sock:
            sock.bind(("127.0.0.1", port))


def test_the_same_server_drives_the_real_robot_protocol(server_on_emulator):
    """--backend mboard on the MBoard emulator's pty: what the robot cannot measure is null."""
    server = server_on_emulator.server
    with server.client() as api:
        health = api.get("/api/health").json()
        assert health == {"status": "ok", "backend": "mboard", "connected": True, "link": health["link"]}
        assert health["link"]["device"] == str(server_on_emulator.link)
        assert api.post("/api/start").status_code == 200
        r = api.put("/api/legs/LH/damage", json={"mode": "unpowered"})
        assert r.status_code == 409 and "unpowered" in r.json()["detail"]
        assert api.put("/api/legs/LH/damage", json={"mode": "lifted"}).status_code == 200
        frame, _ = asyncio.run(_first_frame_where(server.ws_url, lambda f: f["step"] > 5, 5.0))
        assert frame["connected"] and frame["legs"]["LH"] == "lifted"
        assert frame["joints_measured"] is False and len(frame["joints"]) == 18  # commanded angles
        assert frame["pose"] is None and frame["odometry"] is None
        assert len(frame["contacts"]) == 6
        state = api.get("/api/state").json()
        assert state["pose"] is None and state["loop"]["errors"] == 0
        assert api.get("/api/config").json()["speed"] == 1.0
        assert api.put("/api/speed", json={"speed": 2}).status_code == 409


def test_scene_follows_the_robot_without_creating_nodes(tmp_path):
    """The 3D view on a real session: joints, pose, damage colours, trace; one fixed node set."""
    from server.backends.base import LegDamage
    from server.scene import DAMAGE_RGB, HEALTHY_RGB, RobotScene, rgb255
    from server.session import RobotSession
    from server.settings import Settings

    session = RobotSession(Settings(data_dir=tmp_path, viser_port=None))
    scene = RobotScene(session, "127.0.0.1", free_port(), rate_hz=30.0)
    try:
        scene._stop.set()  # drive render() by hand, frame by frame
        scene._thread.join()
        nodes = set(scene.server.scene._handle_from_node_name)
        session.cmd_set_damage("RF", LegDamage.CTR_LOCKED)()
        session.cmd_start()()
        for _ in range(200):
            session._update()
            scene.render(session.latest)
        assert set(scene.server.scene._handle_from_node_name) == nodes
        assert scene.trace.count > 2  # the robot walked and left a trace
        np.testing.assert_allclose(scene.robot.root.position, session.latest.pose[:3], atol=1e-6)
        colours = {leg: {tuple(int(c) for c in m.color) for m in meshes} for leg, meshes in scene._leg_meshes.items()}
        assert colours["RF"] == {rgb255(DAMAGE_RGB[LegDamage.CTR_LOCKED])}
        assert colours["LM"] == {rgb255(HEALTHY_RGB)}
        assert all(scene._leg_meshes[leg] for leg in colours)
    finally:
        scene.close()
        session.robot.close()
