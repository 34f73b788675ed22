"""End to end: ``hexapod-cpg serve`` in a subprocess (real uvicorn, real PyBullet), REST in,
WebSocket telemetry out; the REST scripting example run against it (issue 4)."""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys
import time

import httpx
import pytest
import websockets

from live_server import REPO, LiveServer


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


def test_frames_arrive_at_20_hz_or_more(server):
    async def count(duration_s: float) -> int:
        async with websockets.connect(server.ws_url) as ws:
            await ws.recv()
            n, end = 0, time.monotonic() + duration_s
            while time.monotonic() < end:
                await asyncio.wait_for(ws.recv(), 1.0)
                n += 1
            return n

    assert asyncio.run(count(1.0)) >= 20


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
