"""Safety and security of the server (docs/api.md): token on every mutation when bound to a
non-loopback address, refusal to start without one, WebSocket Origin check."""

from __future__ import annotations

import asyncio
import json
import socket
import subprocess
import sys
from pathlib import Path

import httpx
import pytest
import websockets
from live_server import REPO, LiveServer

from server.guard import MAX_BODY_BYTES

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


def _raw_request(port: int, head: str, body: bytes = b"", timeout_s: float = 10.0) -> str:
    """Send ``head`` (and ``body``) on a raw socket; the status line of the answer."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout_s) as sock:
        sock.sendall(head.encode() + body)
        return sock.recv(4096).decode("latin-1").split("\r\n", 1)[0]


def test_a_large_body_is_refused_before_it_is_read_and_auth_before_parsing(server):
    # 50 MB announced, not one byte of it sent: an answer proves nothing waited for the body.
    head = ("POST /api/experiments HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
            "Content-Length: {length}\r\n{auth}\r\n")
    for auth in ("", f"Authorization: Bearer {TOKEN}\r\n"):
        assert " 413 " in _raw_request(server.port, head.format(length=52428800, auth=auth))
    # Without the token a body is not even parsed: 401, not 422 for the broken JSON.
    assert " 401 " in _raw_request(server.port, head.format(length=5, auth=""), b"{nope")
    # Chunked (no length announced): refused once the bytes received pass 1 MB.
    chunked = (f"PUT /api/network HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer {TOKEN}\r\n"
               "Content-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n")
    chunk = b"%x\r\n%s\r\n" % (MAX_BODY_BYTES // 2, b" " * (MAX_BODY_BYTES // 2))
    assert " 413 " in _raw_request(server.port, chunked, chunk * 3)
    # A body within the limit goes through as before.
    ok = httpx.put(f"{server.url}/api/network", json={"cpgs": 3}, headers=server.headers, timeout=10)
    assert ok.status_code == 200


def test_no_foreign_web_page_can_drive_the_robot(server):
    evil = {"Origin": "http://evil.example", **server.headers}
    r = httpx.post(f"{server.url}/api/start", headers=evil, timeout=10)
    assert r.status_code == 403 and "origin" in r.json()["detail"]
    same = {"Origin": f"http://127.0.0.1:{server.port}", **server.headers}
    assert httpx.post(f"{server.url}/api/pause", headers=same, timeout=10).status_code == 200
    assert httpx.post(f"{server.url}/api/pause", headers=server.headers, timeout=10).status_code == 200  # no Origin
    assert httpx.get(f"{server.url}/api/state", headers={"Origin": "http://evil.example"}, timeout=10).status_code == 200


def test_dns_rebinding_is_refused_on_rest_and_websocket(server):
    rebound = {"Host": "evil.example", "Origin": "http://evil.example"}
    assert httpx.get(f"{server.url}/api/state", headers={"Host": "evil.example"}, timeout=10).status_code == 400
    assert httpx.post(f"{server.url}/api/start", headers={**rebound, **server.headers}, timeout=10).status_code == 400

    async def connect() -> None:
        async with websockets.connect(server.ws_url, origin="http://evil.example",
                                      additional_headers={"Host": "evil.example"}) as ws:
            await asyncio.wait_for(ws.recv(), 5)

    with pytest.raises(websockets.exceptions.InvalidStatus) as refused:
        asyncio.run(connect())
    assert refused.value.response.status_code == 403
    assert httpx.get(f"{server.url}/api/state", headers={"Host": "localhost"}, timeout=10).status_code == 200


def test_allow_host_adds_a_name(tmp_path):
    with LiveServer(tmp_path, "--allow-host", "robot.lan") as s:
        assert httpx.get(f"{s.url}/api/state", headers={"Host": "robot.lan:8000"}, timeout=10).status_code == 200
        assert httpx.get(f"{s.url}/api/state", headers={"Host": "other.lan"}, timeout=10).status_code == 400


@pytest.mark.parametrize("method,path,body", [
    ("PATCH", "/api/cpgs/1", {"period": True}),
    ("PATCH", "/api/cpgs/1", {"synchronized": "yes"}),
    ("PATCH", "/api/cpgs/1", {"synchronized": None}),
    ("PUT", "/api/network", {"cpgs": True}),
    ("PUT", "/api/speed", {"speed": "2"}),
    ("POST", "/api/experiments", {"name": "custom", "trials": True}),
])
def test_request_values_of_the_wrong_json_type_are_refused(server, method, path, body):
    r = httpx.request(method, server.url + path, json=body, headers=server.headers, timeout=10)
    assert r.status_code == 422, r.text


def test_deeply_nested_json_on_the_websocket_is_an_error_reply_and_the_connection_stays(server):
    async def run() -> list[dict]:
        async with websockets.connect(f"{server.ws_url}?token={TOKEN}", max_size=None) as ws:
            replies = []
            for message in ("[" * 100_000, json.dumps({"cmd": "set_cpg", "id": 1, "period": True}),
                            json.dumps({"cmd": "pause", "ref": "still here"})):
                await ws.send(message)
                while True:
                    reply = json.loads(await asyncio.wait_for(ws.recv(), 5))
                    if reply["type"] != "frame":
                        replies.append(reply)
                        break
            return replies

    nested, wrong_type, ack = asyncio.run(run())
    assert (nested["type"], nested["status"]) == ("error", 422)
    assert (wrong_type["type"], wrong_type["status"]) == ("error", 422)
    assert (ack["type"], ack["ref"]) == ("ack", "still here")


def listening_addresses(port: int) -> set[str]:
    """Local addresses with a TCP socket listening on ``port`` (Linux /proc/net/tcp*)."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.rsplit(":", 1)
            if state == "0A" and int(hex_port, 16) == port:
                found.add(address)
    return found


def test_the_3d_view_listens_on_loopback_unless_asked(tmp_path):
    with LiveServer(tmp_path, host="0.0.0.0", token=TOKEN, viser=True) as s:
        assert httpx.get(f"http://127.0.0.1:{s.viser_port}/", timeout=10).status_code == 200
        assert listening_addresses(s.viser_port) == {"0100007F"}  # 127.0.0.1 only
        assert "without authentication" not in s.output()
    with LiveServer(tmp_path, "--viser-host", "0.0.0.0", token=TOKEN, viser=True) as s:
        assert listening_addresses(s.viser_port) <= {"00000000", "00000000000000000000000000000000"}
        assert "without authentication" in s.output()


def test_the_token_is_in_no_log_line_and_the_websocket_takes_it_as_a_subprotocol(tmp_path):
    with LiveServer(tmp_path, "--log-level", "info", token=TOKEN) as s:
        command = {"cmd": "pause", "ref": 1}
        for _ in range(3):
            assert asyncio.run(_reply(f"{s.ws_url}?token={TOKEN}", command))["type"] == "ack"
        via_subprotocol = asyncio.run(_reply(s.ws_url, command, subprotocols=[f"bearer.{TOKEN}"]))
        assert via_subprotocol["type"] == "ack"
        assert asyncio.run(_reply(s.ws_url, command, subprotocols=["bearer.wrong-token"]))["status"] == 401
        assert httpx.post(f"{s.url}/api/pause", headers=s.headers, timeout=10).status_code == 200
        log = s.output()
    assert "WebSocket /ws?token=***" in log  # the connections were logged ...
    assert TOKEN not in log  # ... without the secret


@pytest.mark.parametrize("path,body", [
    ("/api/experiments", '{"name": "custom", "settings": {"settle_s": Infinity}}'),
    ("/api/experiments", '{"name": "custom", "max_time_s": 1e999}'),
    ("/api/experiments", '{"name": "fig10", "settings": {"sim": {"physics_dt_s": NaN}}}'),
    ("/api/compensate", '{"damage": {"RF": "lifted"}, "base_period": 4, "settings": {"settle_s": -Infinity}}'),
])
def test_job_settings_must_be_finite(server, path, body):
    r = httpx.post(server.url + path, content=body, timeout=10,
                   headers={**server.headers, "Content-Type": "application/json"})
    assert r.status_code == 422 and "finite" in r.text, r.text
