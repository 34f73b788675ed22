"""Safety and security of the server (docs/api.md): token on every mutation when bound to a
non-loopback address, refusal to start without one, WebSocket Origin check."""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys

import httpx
import pytest
import websockets
from live_server import REPO, LiveServer

TOKEN = "s3cret-token-for-tests"


def test_refuses_to_bind_a_non_loopback_address_without_a_token(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "server.cli", "serve", "--host", "0.0.0.0", "--no-viser", "--data-dir", str(tmp_path)],
        cwd=REPO, capture_output=True, text=True, timeout=60,
    )
    assert out.returncode == 2
    assert "token" in out.stderr and "0.0.0.0" in out.stderr


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    # Bound to every address; the tests only talk to it over loopback.
    with LiveServer(tmp_path_factory.mktemp("sec"), host="0.0.0.0", token=TOKEN) as s:
        yield s


MUTATIONS = [
    ("POST", "/api/start", None),
    ("POST", "/api/pause", None),
    ("POST", "/api/reset", None),
    ("POST", "/api/estop", None),
    ("DELETE", "/api/estop", None),
    ("PATCH", "/api/cpgs/1", {"period": 5}),
    ("PUT", "/api/network", {"cpgs": 6}),
    ("POST", "/api/gait", {"gait": "tripod"}),
    ("PUT", "/api/legs/RF/damage", {"mode": "lifted"}),
    ("DELETE", "/api/legs/RF/damage", None),
    ("PUT", "/api/drive", {"direction": "left"}),
    ("PUT", "/api/speed", {"speed": 2}),
    ("POST", "/api/recordings", {}),
    ("DELETE", "/api/recordings/x", None),
    ("POST", "/api/experiments", {"name": "custom"}),
    ("DELETE", "/api/experiments/x", None),
    ("POST", "/api/compensate", {}),
    ("DELETE", "/api/compensate/x", None),
    ("POST", "/api/compensate/x/apply", None),
]


@pytest.mark.parametrize("method,path,body", MUTATIONS)
def test_every_mutation_needs_the_token(server, method, path, body):
    for headers in ({}, {"Authorization": "Bearer wrong-token-value"}, {"Authorization": TOKEN}):
        r = httpx.request(method, server.url + path, json=body, headers=headers, timeout=10)
        assert r.status_code == 401, (method, path, headers, r.text)


def test_reads_are_open_and_the_token_unlocks_mutations(server):
    assert httpx.get(f"{server.url}/api/state").status_code == 200
    assert httpx.get(f"{server.url}/api/config").json()["token_required"] is True
    before = httpx.get(f"{server.url}/api/state").json()["cpgs"][1]["period"]
    r = httpx.patch(f"{server.url}/api/cpgs/1", json={"period": 9 if before != 9 else 8}, headers=server.headers)
    assert r.status_code == 200
    assert httpx.get(f"{server.url}/api/state").json()["cpgs"][1]["period"] == (9 if before != 9 else 8)


async def _reply(url: str, command: dict, **kwargs) -> dict:
    async with websockets.connect(url, **kwargs) as ws:
        await ws.send(json.dumps(command))
        while True:
            message = json.loads(await asyncio.wait_for(ws.recv(), 5))
            if message["type"] != "frame":
                return message


def test_ws_commands_need_the_token(server):
    command = {"cmd": "set_drive", "direction": "right", "ref": 1}
    denied = asyncio.run(_reply(server.ws_url, command))
    assert (denied["type"], denied["status"]) == ("error", 401)
    denied = asyncio.run(_reply(server.ws_url + "?token=nope", command))
    assert denied["status"] == 401
    assert asyncio.run(_reply(f"{server.ws_url}?token={TOKEN}", command))["type"] == "ack"
    assert httpx.get(f"{server.url}/api/state").json()["drive"] == "right"


def test_ws_rejects_foreign_browser_origins(server):
    async def connect(origin: str) -> None:
        async with websockets.connect(server.ws_url, origin=origin) as ws:
            await asyncio.wait_for(ws.recv(), 5)

    with pytest.raises(websockets.exceptions.InvalidStatus) as refused:
        asyncio.run(connect("http://evil.example"))
    assert refused.value.response.status_code == 403
    asyncio.run(connect(f"http://127.0.0.1:{server.port}"))  # the dashboard's own origin


def test_the_loop_kept_running_through_all_of_it(server):
    s = httpx.get(f"{server.url}/api/state").json()
    assert s["loop"]["errors"] == 0 and s["loop"]["updates"] > 0
    assert httpx.get(f"{server.url}/api/health").json()["status"] == "ok"
