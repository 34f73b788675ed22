"""REST and WebSocket API on the real app: real session loop, real PyBullet robot (docs/api.md)."""

from __future__ import annotations

import time

import numpy as np
import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.schemas import Frame, State
from server.settings import Settings
from live_server import wait_for


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    settings = Settings(data_dir=tmp_path_factory.mktemp("data"), viser_port=None, speed=4.0, allowed_hosts=("testserver",))
    with TestClient(create_app(settings)) as c:
        yield c


def state(client) -> dict:
    response = client.get("/api/state")
    assert response.status_code == 200
    return response.json()


def test_health_config_and_state_follow_the_schema(client):
    assert client.get("/api/health").json() == {"status": "ok", "backend": "sim", "connected": True}
    config = client.get("/api/config").json()
    assert config["backend"] == "sim" and config["viser_port"] is None and config["token_required"] is False
    assert config["target_hz"] == 20.0 and config["speed"] == 4.0
    assert config["sim"]["engine"] == "pybullet"
    s = State.model_validate(state(client))
    assert [c.role.value for c in s.cpgs] == ["master", "client", "client"]
    assert [c.legs for c in s.cpgs] == [["RF", "LF"], ["RM", "LM"], ["RH", "LH"]]
    assert set(s.legs) == {"RF", "RM", "RH", "LF", "LM", "LH"}
    assert s.loop.target_hz == 80.0


def test_start_walks_and_pause_stops(client):
    assert client.post("/api/start").json()["ok"] is True
    s = wait_for(lambda: state(client), lambda s: s["step"] > 40)
    assert s["running"] and s["step"] > 40 and s["t"] > 1.9
    assert s["loop"]["rate_hz"] > 0 and s["loop"]["updates"] > 40
    client.post("/api/pause")
    paused = wait_for(lambda: state(client), lambda s: not s["running"])
    time.sleep(0.2)
    assert state(client)["step"] == paused["step"]


def test_cpg_period_and_synchronisation_change_live(client):
    r = client.patch("/api/cpgs/1", json={"period": 5, "synchronized": False})
    assert r.status_code == 200, r.text
    cpg = state(client)["cpgs"][1]
    assert (cpg["period"], cpg["synchronized"], cpg["effective_period"]) == (5, False, 5)
    r = client.patch("/api/cpgs/2", json={"period": None})
    assert r.status_code == 200 and state(client)["cpgs"][2]["period"] is None  # chaos
    # A synchronized client follows the master: the reply says when its own period counts.
    assert r.json()["detail"] == "CPG 2: period chaos, applies when desynchronized"
    assert client.patch("/api/cpgs/1", json={"period": 6}).json()["detail"] == "CPG 1: period 6"  # desynchronized
    assert client.patch("/api/cpgs/2", json={"synchronized": True}).status_code == 200
    assert state(client)["cpgs"][2]["effective_period"] == state(client)["cpgs"][0]["period"]


def test_cpg_errors_are_4xx_naming_what_is_wrong(client):
    r = client.patch("/api/cpgs/0", json={"synchronized": True})
    assert r.status_code == 409 and "master" in r.json()["detail"]
    r = client.patch("/api/cpgs/7", json={"period": 4})
    assert r.status_code == 404 and "CPG 7" in r.json()["detail"]
    r = client.patch("/api/cpgs/1", json={"period": 11})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "period"]
    r = client.patch("/api/cpgs/1", json={"period": "fast"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "period"]
    r = client.patch("/api/cpgs/1", json={"periode": 4})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "periode"]
    assert client.patch("/api/cpgs/1", json={}).status_code == 422
    assert client.patch("/api/cpgs/x", json={"period": 4}).status_code == 422
    assert client.patch("/api/cpgs/1", content=b"\xff\xfe not json").status_code == 422


def test_an_unknown_path_is_404_naming_it_whatever_the_method(client):
    for method, path in (("GET", "/nope"), ("POST", "/nope"), ("PUT", "/api/nope"), ("DELETE", "/x/y"),
                         ("PATCH", "/api/cpgs/1/nope"), ("OPTIONS", "/api/nope")):
        r = client.request(method, path)
        assert (r.status_code, r.json()) == (404, {"detail": f"no such path: {path}"}), (method, path)
    # A known path, a route or one of the dashboard's files, refuses a method it does not
    # have with 405; OPTIONS on a route names its methods.
    r = client.delete("/api/state")
    assert r.status_code == 405 and r.headers["allow"] == "GET, OPTIONS"
    r = client.post("/index.html")
    assert r.status_code == 405 and r.headers["allow"] == "GET, HEAD"
    r = client.options("/api/state")
    assert r.status_code == 204 and r.headers["allow"] == "GET, OPTIONS"


def test_network_and_gait(client):
    assert client.put("/api/network", json={"cpgs": 6}).status_code == 200
    cpgs = state(client)["cpgs"]
    assert [c["legs"] for c in cpgs] == [[leg] for leg in ("RF", "RM", "RH", "LF", "LM", "LH")]
    r = client.put("/api/network", json={"cpgs": 2})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "cpgs"]
    assert client.post("/api/gait", json={"gait": "tetrapod"}).status_code == 200
    cpgs = state(client)["cpgs"]
    assert {c["period"] for c in cpgs} == {5} and all(c["synchronized"] for c in cpgs[1:])
    assert client.post("/api/gait", json={"gait": "gallop"}).status_code == 422
    assert client.put("/api/network", json={"cpgs": 3}).status_code == 200
    assert len(state(client)["cpgs"]) == 3


def test_leg_damage_and_repair(client):
    r = client.put("/api/legs/RH/damage", json={"mode": "lifted"})
    assert r.status_code == 200, r.text
    assert state(client)["legs"]["RH"]["damage"] == "lifted"
    assert client.put("/api/legs/XX/damage", json={"mode": "lifted"}).status_code == 404
    r = client.put("/api/legs/RH/damage", json={"mode": "broken"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "mode"]
    assert client.delete("/api/legs/RH/damage").status_code == 200
    assert state(client)["legs"]["RH"]["damage"] is None
    assert client.delete("/api/legs/rh/damage").status_code == 404


def test_drive(client):
    assert client.put("/api/drive", json={"direction": "left"}).status_code == 200
    assert state(client)["drive"] == "left"
    assert client.put("/api/drive", json={"direction": "up"}).status_code == 422
    assert client.put("/api/drive", json={"direction": "forward"}).status_code == 200


def test_speed_changes_the_pace_live(client):
    assert client.put("/api/speed", json={"speed": 8}).json()["detail"] == "speed 8x"
    assert client.get("/api/config").json()["speed"] == 8.0
    assert state(client)["loop"]["target_hz"] == 160.0
    assert client.put("/api/speed", json={"speed": None}).status_code == 200
    assert state(client)["loop"]["target_hz"] is None
    for bad in (0, 1e-300, 1e9):
        r = client.put("/api/speed", json={"speed": bad})
        assert r.status_code == 422 and r.json()["detail"][0]["loc"][:2] == ["body", "speed"]
    # Slow enough for one update per second: commands still apply at once between updates.
    client.post("/api/start")
    assert client.put("/api/speed", json={"speed": 0.05}).status_code == 200
    t0 = time.monotonic()
    assert client.patch("/api/cpgs/2", json={"period": 8, "synchronized": False}).status_code == 200
    assert client.post("/api/estop").status_code == 200
    assert time.monotonic() - t0 < 0.5
    s = state(client)
    assert s["estop"] and s["cpgs"][2]["period"] == 8
    client.delete("/api/estop")
    assert client.put("/api/speed", json={"speed": 4}).status_code == 200
    assert state(client)["loop"]["target_hz"] == 80.0


def test_estop_holds_posture_and_is_latched(client):
    client.post("/api/start")
    wait_for(lambda: state(client), lambda s: s["running"])
    assert client.post("/api/estop").status_code == 200
    held = state(client)
    assert held["estop"] and not held["running"]
    with client.websocket_connect("/ws") as ws:
        frames = [ws.receive_json() for _ in range(5)]
    # The motors hold one posture; the simulator does not step (docs/api.md): one moment.
    assert all(f["estop"] for f in frames)
    assert all((f["motors"], f["t"], f["pose"]) == (frames[0]["motors"], held["t"], held["pose"]) for f in frames)
    r = client.post("/api/start")
    assert r.status_code == 409 and "estop" in r.json()["detail"]
    assert client.delete("/api/estop").status_code == 200
    s = state(client)
    assert not s["estop"] and not s["running"]
    assert client.post("/api/start").status_code == 200


def test_robot_time_stands_still_while_paused_or_estopped(client):
    client.post("/api/start")
    wait_for(lambda: state(client), lambda s: s["step"] > 10)
    assert client.post("/api/pause").status_code == 200
    paused = state(client)
    time.sleep(0.3)  # 24 updates at this speed, had the robot been stepped
    assert client.post("/api/estop").status_code == 200
    time.sleep(0.3)
    estopped = state(client)
    assert client.delete("/api/estop").status_code == 200
    cleared = state(client)
    time.sleep(0.3)
    still = state(client)
    for s in (estopped, cleared, still):
        assert (s["t"], s["step"], s["pose"]) == (paused["t"], paused["step"], paused["pose"])
    # Robot time is the updates walked: every one since the reset, nothing else.
    assert paused["t"] == pytest.approx(paused["step"] / 20, abs=1e-9)
    assert client.post("/api/start").status_code == 200
    walked = wait_for(lambda: state(client), lambda s: s["step"] > paused["step"] + 5)
    assert walked["t"] == pytest.approx(walked["step"] / 20, abs=1e-9)


def test_reset_returns_to_origin_and_keeps_settings(client):
    client.patch("/api/cpgs/1", json={"period": 6, "synchronized": False})
    client.put("/api/legs/LM/damage", json={"mode": "ctr_locked"})
    client.post("/api/start")
    wait_for(lambda: state(client), lambda s: s["t"] > 1.0)
    client.post("/api/pause")  # so the state read next is the reset one, however slow the machine
    assert client.post("/api/reset").status_code == 200
    s = state(client)
    assert s["t"] == 0.0 and s["step"] == 0
    assert abs(s["pose"]["x"]) < 0.02 and abs(s["pose"]["y"]) < 0.02
    assert abs(s["odometry"]["distance_m"]) < 0.02
    assert (s["cpgs"][1]["period"], s["cpgs"][1]["synchronized"]) == (6, False)
    assert s["legs"]["LM"]["damage"] == "ctr_locked"
    client.delete("/api/legs/LM/damage")


def test_ws_frames_follow_the_schema_and_commands_are_acked(client):
    client.post("/api/start")
    with client.websocket_connect("/ws") as ws:
        frame = Frame.model_validate(ws.receive_json())
        assert len(frame.motors) == 19 and len(frame.joints) == 18 and len(frame.swing) == 6
        assert frame.joints_measured and frame.pose is not None
        assert np.all(np.abs(frame.motors) <= 1.0)
        ws.send_json({"cmd": "set_cpg", "id": 2, "period": 9, "synchronized": False, "ref": "a"})
        ws.send_json({"cmd": "set_cpg", "id": 0, "synchronized": False, "ref": "b"})
        ws.send_json({"cmd": "set_damage", "leg": "ZZ", "mode": "lifted", "ref": "c"})
        ws.send_json({"cmd": "set_network", "cpgs": 4, "ref": "d"})
        ws.send_text("not json")
        replies, frames_after = [], []
        while len(replies) < 5:
            message = ws.receive_json()
            (frames_after if message["type"] == "frame" else replies).append(message)
        assert replies[0] == {"type": "ack", "cmd": "set_cpg", "ref": "a", "detail": "CPG 2: period 9, desynchronized"}
        assert (replies[1]["type"], replies[1]["status"], replies[1]["ref"]) == ("error", 409, "b")
        assert (replies[2]["status"], replies[2]["ref"]) == (404, "c")
        assert (replies[3]["status"], replies[3]["detail"][0]["loc"]) == (422, ["cpgs"])
        assert replies[4]["status"] == 422
        frame = wait_for(ws.receive_json, lambda m: m["type"] == "frame" and m["cpgs"][2]["period"] == 9)
        assert frame["cpgs"][2]["period"] == 9


def test_a_recording_stops_by_itself_after_its_duration(client):
    client.post("/api/start")
    rec = client.post("/api/recordings", json={"name": "short", "max_duration_s": 0.5})
    assert rec.status_code == 201, rec.text
    done = wait_for(lambda: client.get(f"/api/recordings/{rec.json()['id']}").json(), lambda r: not r["active"])
    assert not done["active"] and 9 <= done["rows"] <= 12  # 0.5 s of robot time at 20 updates/s
    lines = client.get(done["csv_url"]).text.strip().splitlines()
    assert len(lines) == done["rows"] + 1 and lines[0].startswith("t_s,step,")
    assert client.get("/api/recordings/nope").status_code == 404
    assert client.post("/api/recordings", json={"max_duration_s": -1}).status_code == 422


def test_an_update_that_raises_is_logged_and_the_loop_goes_on(tmp_path):
    # On the session itself: the server's runs in the robot process, out of a test's reach.
    from server.session import RobotSession

    session = RobotSession(Settings(data_dir=tmp_path, viser_port=None, speed=4.0))
    apply = session.robot.apply
    calls = {"n": 0}

    def flaky_apply(commands):
        calls["n"] += 1
        if calls["n"] == 1:
            raise RuntimeError("injected fault")
        return apply(commands)

    session.robot.apply = flaky_apply
    session.start_loop()
    try:
        session.submit(session.cmd_start()).result(10)
        wait_for(lambda: calls["n"], lambda n: n > 5)
        assert session.loop_summary()["errors"] == 1
        step = session.latest.step
        assert wait_for(lambda: session.latest.step, lambda s: s > step + 5) > step + 5
        assert session.loop_alive
    finally:
        session.stop_loop()


def test_lifespan_stops_every_thread_and_port_it_started(tmp_path):
    import socket
    import threading

    from live_server import free_port

    before = set(threading.enumerate())
    viser_port = free_port()
    settings = Settings(data_dir=tmp_path, viser_port=viser_port, allowed_hosts=("testserver",))
    with TestClient(create_app(settings)) as c:
        assert c.get("/api/config").json()["viser_port"] == viser_port
        assert c.post("/api/start").status_code == 200
        started = set(threading.enumerate()) - before
        assert {"robot-link", "recorder", "experiments", "viser-scene"} <= {t.name for t in started}
        robot = c.app.state.session._process
        assert robot.is_alive()
    leftover = wait_for(lambda: [t for t in started if t.is_alive()], lambda alive: not alive)
    assert not leftover, [t.name for t in leftover]
    assert not robot.is_alive() and robot.exitcode == 0
    with socket.socket() as s:
        s.bind(("127.0.0.1", viser_port))
