"""The control server on the MBoard: a real server process on the board emulator process
(amosii.md §8): sensors in state and telemetry, a pause that holds the posture, the link
watched while paused, the angles actually sent."""

from __future__ import annotations

import json
import time

import numpy as np
from websockets.sync.client import connect

from controller.layout import CTR, LEGS, commands_to_joint_angles
from server.backends.mboard import CTR_LIFTED_COMMAND
from server.backends.mboard_protocol import commands_from_channels

from live_server import LiveServer
from test_mboard import STANDING, wait_for


def frame(server: LiveServer, predicate, timeout_s: float = 5.0) -> dict:
    with connect(server.ws_url, open_timeout=5) as ws:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            message = json.loads(ws.recv(timeout=timeout_s))
            if message["type"] == "frame" and predicate(message):
                return message
    raise AssertionError("no such frame")


def test_mboard_session_shows_sensors_holds_a_pause_and_watches_the_link(server_on_emulator):
    server, emulator = server_on_emulator.server, server_on_emulator.emulator
    with server.client() as api:
        health = api.get("/api/health").json()
        assert health["link"]["device"] == str(server_on_emulator.link) and health["link"]["connected"] is True

        assert api.put("/api/legs/RF/damage", json={"mode": "lifted"}).status_code == 200
        assert api.post("/api/start").status_code == 200
        walking = frame(server, lambda f: f["step"] > 30)
        state = api.get("/api/state").json()
        for shown in (walking, state):
            assert len(shown["foot_sensors"]) == 6 and all(0.0 <= v <= 1.0 for v in shown["foot_sensors"])
            assert "foot_R0_raw" in shown["sensors"] and "foot_R0" in shown["sensors"]
        assert (walking["network"], walking["drive"]) == (3, "forward")
        # Not measured, the joints are what the board was sent: RF held up by the damage
        # override, whatever the controller commands for it.
        rf = LEGS.index("RF")
        sent_rf_ctr = commands_to_joint_angles(np.where(np.arange(19) == 6 + rf, CTR_LIFTED_COMMAND, 0.0))[6 + rf]
        assert not walking["joints_measured"]
        assert abs(walking["joints"][6 + rf] - sent_rf_ctr) < 0.02
        assert abs(walking["motors"][CTR][rf] - CTR_LIFTED_COMMAND) > 0.1

        assert api.post("/api/pause").status_code == 200
        time.sleep(0.3)
        paused = emulator.state()
        time.sleep(1.0)  # twice the board's watchdog timeout
        later = emulator.state()
        assert later["frames"] > paused["frames"] + 10  # still streaming ...
        assert later["channels"] == paused["channels"]  # ... the held posture, not standing
        assert not np.allclose(commands_from_channels(bytes(later["channels"])), STANDING, atol=0.05)

        emulator.pull_cable()
        assert wait_for(lambda: not api.get("/api/health").json()["connected"], 3.0)
        assert api.get("/api/health").json()["status"] == "degraded"
        assert api.get("/api/state").json()["connected"] is False


def _send_large_body(port: int, megabytes: int) -> str:
    """POST ``megabytes`` MB, chunked, as fast as the server takes them; its status line."""
    import socket

    with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
        sock.sendall(b"POST /api/experiments HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                     b"Transfer-Encoding: chunked\r\n\r\n")
        chunk = b"%x\r\n%s\r\n" % (1 << 20, b" " * (1 << 20))
        try:
            for _ in range(megabytes):
                sock.sendall(chunk)
        except OSError:
            pass  # refused midway: the server closed the connection
        try:
            return sock.recv(4096).decode("latin-1").split("\r\n", 1)[0]
        except OSError:
            return "closed"


def test_large_requests_do_not_stall_the_loop_on_the_real_robot(server_on_emulator):
    """Three 50 MB bodies at once once stood the walking robot through the driver's watchdog."""
    import concurrent.futures

    server = server_on_emulator.server
    with server.client() as api:
        assert api.post("/api/start").status_code == 200
        before = api.get("/api/health").json()["link"]
        overruns = api.get("/api/state").json()["loop"]["overruns"]
        with concurrent.futures.ThreadPoolExecutor(3) as pool:
            answers = list(pool.map(lambda _: _send_large_body(server.port, 50), range(3)))
        assert all(" 413 " in a or a == "closed" for a in answers), answers
        after = api.get("/api/health").json()["link"]
        state = api.get("/api/state").json()
    assert after["watchdog_stops"] == before["watchdog_stops"] == 0
    assert state["running"] and state["connected"] and state["loop"]["overruns"] == overruns
