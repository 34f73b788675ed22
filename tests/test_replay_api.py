"""Replay of a recording over REST: bounded pages of frames and one thinned path, read-only
(docs/api.md, "REST")."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient
from live_server import wait_for

from server.app import create_app
from server.schemas import Frame, ReplayFrame
from server.settings import Settings


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A server (unpaced) with one finished recording of 2 s robot time across a reset."""
    settings = Settings(data_dir=tmp_path_factory.mktemp("replay"), viser_port=None, speed=None,
                        allowed_hosts=("testserver",))
    with TestClient(create_app(settings)) as client:
        client.put("/api/legs/RH/damage", json={"mode": "ctr_locked"}).raise_for_status()
        client.post("/api/start").raise_for_status()
        rec = client.post("/api/recordings", json={"name": "replay test"}).json()
        wait_for(lambda: client.get("/api/state").json()["t"], lambda t: t > 1.0, 30)
        client.post("/api/reset").raise_for_status()
        wait_for(lambda: client.get("/api/state").json()["t"], lambda t: t > 1.0, 30)
        client.post("/api/pause").raise_for_status()
        rec = client.delete(f"/api/recordings/{rec['id']}").json()
        yield client, rec


def test_pages_are_frames_in_the_telemetry_shape(recorded):
    client, rec = recorded
    assert rec["rows"] > 40
    page = client.get(f"/api/recordings/{rec['id']}/frames", params={"start": 10, "count": 25}).json()
    assert page["recording"]["id"] == rec["id"] and page["start"] == 10
    frames = [ReplayFrame.model_validate(f) for f in page["frames"]]
    assert [f.row for f in frames] == list(range(10, 35))
    # The fields a dashboard panel reads are the telemetry frame's, under the same names.
    shared = set(ReplayFrame.model_fields) - {"row"}
    assert shared <= set(Frame.model_fields)
    f = frames[0]
    assert f.network == 3 and [c.id for c in f.cpgs] == [0, 1, 2]
    assert f.legs["RH"] == "ctr_locked" and f.legs["RF"] is None
    assert f.cpgs[1].synchronized and f.cpgs[1].effective_period == f.cpgs[0].period == 4
    assert f.pose is not None and f.contacts is not None and f.joints_measured
    # The same rows as the CSV download.
    csv_rows = client.get(rec["csv_url"]).text.strip().splitlines()[1:]
    steps = [int(line.split(",")[1]) for line in csv_rows]
    assert [f.step for f in frames] == steps[10:35]


def test_pages_are_bounded_and_end_with_the_recording(recorded):
    client, rec = recorded
    assert client.get(f"/api/recordings/{rec['id']}/frames", params={"count": 2001}).status_code == 422
    tail = client.get(f"/api/recordings/{rec['id']}/frames", params={"start": rec["rows"] - 3, "count": 10}).json()
    assert len(tail["frames"]) == 3
    assert client.get("/api/recordings/nope/frames").status_code == 404
    assert client.get("/api/recordings/nope/path").status_code == 404


def test_the_path_is_thinned_and_starts_again_at_a_reset(recorded):
    client, rec = recorded
    path = client.get(f"/api/recordings/{rec['id']}/path", params={"max_points": 10}).json()
    rows = [p[0] for p in path["points"]]
    assert len(rows) <= 12 and rows[-1] == rec["rows"] - 1 and rows == sorted(rows)
    assert len(path["resets"]) == 1
    reset = path["resets"][0]
    assert reset in rows  # the first point after the reset is kept: the path starts there
    full = client.get(f"/api/recordings/{rec['id']}/path").json()
    assert len(full["points"]) == rec["rows"]
    frame = client.get(f"/api/recordings/{rec['id']}/frames", params={"start": reset, "count": 1}).json()["frames"][0]
    assert full["points"][reset][1:] == [frame["pose"]["x"], frame["pose"]["y"]]
