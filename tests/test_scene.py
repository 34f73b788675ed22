"""The viser 3D view without a browser: camera framing, foot contact markers, the follow
switch over REST (docs/api.md, "3D view")."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yourdfpy
from fastapi.testclient import TestClient
from live_server import free_port, wait_for

from server.app import create_app
from server.scene import (CAMERA_DIRECTION, URDF_PATH, RobotScene, framing_distance, standing_corners,
                          view_fraction)
from server.session import RobotSession
from server.settings import Settings


def test_the_standing_robot_fills_a_third_of_the_view_height():
    corners = standing_corners(yourdfpy.URDF.load(URDF_PATH))
    distance = framing_distance(corners)
    assert view_fraction(corners, distance) == pytest.approx(1 / 3, abs=1e-6)
    # Closer is bigger: the old fixed offset (1.24 m at viser's 75 degree lens) showed it at a fifth.
    assert view_fraction(corners, distance / 2) > 0.5
    assert view_fraction(corners, 1.24, fov=np.deg2rad(75)) < 0.22
    # Behind, left and above the body.
    assert CAMERA_DIRECTION[0] < 0 < CAMERA_DIRECTION[1] and CAMERA_DIRECTION[2] > 0


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    session = RobotSession(Settings(data_dir=tmp_path_factory.mktemp("scene"), viser_port=None))
    s = RobotScene(session, "127.0.0.1", free_port(), 30.0)
    yield s
    s.close()
    session.robot.close()


def test_foot_markers_are_filled_on_the_ground_and_wire_in_the_air(scene):
    contacts = np.array([True, False, True, False, True, False])
    scene.render(dataclasses.replace(scene.session.latest, contacts=contacts))
    assert [not m.wireframe for m in scene._contacts] == contacts.tolist()
    scene.render(dataclasses.replace(scene.session.latest, contacts=~contacts))
    assert [not m.wireframe for m in scene._contacts] == (~contacts).tolist()
    # Each marker sits on its leg's foot.
    assert [m.name.rsplit("/", 2)[-2] for m in scene._contacts] == ["foot_RF", "foot_RM", "foot_RH", "foot_LF", "foot_LM", "foot_LH"]


def test_the_follow_switch_is_a_rest_setting(tmp_path):
    with TestClient(create_app(Settings(data_dir=tmp_path, viser_port=free_port(), allowed_hosts=("testserver",)))) as client:
        assert client.get("/api/view3d").json() == {"follow": True, "replay": None}
        assert client.put("/api/view3d", json={"follow": False}).json() == {"follow": False, "replay": None}
        assert client.app.state.scene.follow is False
        assert client.get("/api/view3d").json()["follow"] is False
        assert client.put("/api/view3d", json={"follow": 1}).status_code == 422  # a bool, strictly
    with TestClient(create_app(Settings(data_dir=tmp_path, viser_port=None, allowed_hosts=("testserver",)))) as client:
        response = client.get("/api/view3d")
        assert response.status_code == 404 and "--no-viser" in response.json()["detail"]


def test_a_replayed_update_is_a_ghost_the_camera_follows(scene):
    angles = np.zeros(19)
    scene.show_replay(angles, np.array([0.5, -0.2, 0.1, 0.0, 0.0, 0.3]))
    assert scene.replaying and scene._replay.root.visible
    assert np.allclose(scene._replay.root.position, (0.5, -0.2, 0.1))
    scene.hide_replay()
    assert not scene.replaying and not scene._replay.root.visible


def test_the_replay_ghost_over_rest(tmp_path):
    settings = Settings(data_dir=tmp_path, viser_port=free_port(), speed=None, allowed_hosts=("testserver",))
    with TestClient(create_app(settings)) as client:
        client.post("/api/start").raise_for_status()
        rec = client.post("/api/recordings", json={}).json()
        wait_for(lambda: client.get(f"/api/recordings/{rec['id']}").json()["rows"], lambda n: n > 5, 30)
        client.delete(f"/api/recordings/{rec['id']}").raise_for_status()
        shown = {"recording": rec["id"], "row": 3}
        assert client.put("/api/view3d/replay", json=shown).json() == shown
        scene = client.app.state.scene
        assert scene.replaying and client.get("/api/view3d").json()["replay"] == shown
        frame = client.get(f"/api/recordings/{rec['id']}/frames", params={"start": 3, "count": 1}).json()["frames"][0]
        assert np.allclose(scene._replay.root.position, [frame["pose"][k] for k in "xyz"])
        assert client.put("/api/view3d/replay", json={**shown, "row": 10**6}).status_code == 404
        assert client.put("/api/view3d/replay", json={**shown, "recording": "nope"}).status_code == 404
        assert client.delete("/api/view3d/replay").status_code == 204
        assert not scene.replaying and client.get("/api/view3d").json()["replay"] is None


def test_nobody_watching_keeps_the_path_and_writes_nothing(scene):
    """Without a viewer the scene thread only keeps the path; the next render writes all."""
    before = scene.trace.count
    latest = scene.session.latest
    moved = dataclasses.replace(latest, pose=np.array([3.0, 1.0, 0.1, 0.0, 0.0, 0.0]))
    real = scene.session
    scene.session = type("Watched", (), {"latest": moved})()
    try:
        wait_for(lambda: scene.trace.count, lambda n: n == before + 1, 5)
        assert scene._stale and scene.trace.count == before + 1 and np.allclose(scene.trace.points[scene.trace.count - 1][:2], (3, 1))
        assert not np.allclose(scene.robot.root.position, (3.0, 1.0, 0.1))  # nothing written
        scene.render(moved, full=True)
        assert np.allclose(scene.robot.root.position, (3.0, 1.0, 0.1))
    finally:
        scene.session = real
