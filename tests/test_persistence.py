"""Experiments and recordings live in SQLite in the data directory: they survive a restart,
and a crash loses nothing already reported as saved (docs/api.md)."""

from __future__ import annotations

import csv
import io
import time

import httpx
from live_server import LiveServer, wait_for

from controller.layout import MOTOR_NAMES

TINY_CUSTOM = {"name": "custom", "trials": 2, "seed": 3,
               "settings": {"periods": [4, 4, 4], "distance_m": 0.02, "max_time_s": 3.0}}


def test_experiment_runs_headless_and_survives_a_restart(tmp_path):
    with LiveServer(tmp_path) as server, server.client() as api:
        api.post("/api/start")
        r = api.post("/api/experiments", json=TINY_CUSTOM)
        assert r.status_code == 202, r.text
        job_id = r.json()["id"]
        job = wait_for(lambda: api.get(f"/api/experiments/{job_id}").json(), lambda j: j["status"] == "done", 90)
        assert job["status"] == "done", job
        assert job["progress"] == 1.0 and len(job["result"]["trials"]) == 2
        assert job["result"]["summary"]["custom"]["trials"] == 2
        assert job["figures"] and all(api.get(url).headers["content-type"] == "image/png" for url in job["figures"])
        trials = list(csv.DictReader(io.StringIO(api.get(job["trials_csv"]).text)))
        assert len(trials) == 2
        # The live robot kept stepping at its rate while the job ran.
        s = api.get("/api/state").json()
        assert s["running"] and s["loop"]["errors"] == 0
        bad = api.post("/api/experiments", json={"name": "custom", "settings": {"periods": [4, 42, 4]}})
        assert bad.status_code == 422 and "periods" in bad.json()["detail"][0]["msg"]
        bad = api.post("/api/experiments", json={"name": "fig13", "settings": {"sim": {"solver_iterations": 0}}})
        assert bad.status_code == 422 and "solver_iterations" in bad.json()["detail"][0]["msg"]
    with LiveServer(tmp_path) as server:
        again = httpx.get(f"{server.url}/api/experiments/{job_id}").json()
        assert again == job
        assert httpx.get(f"{server.url}{job['figures'][0]}").status_code == 200


def test_a_job_cut_off_by_a_restart_is_reported_interrupted(tmp_path):
    with LiveServer(tmp_path) as server, server.client() as api:
        slow = {"name": "custom", "settings": {"distance_m": 50.0, "max_time_s": 600.0}}
        job_id = api.post("/api/experiments", json=slow).json()["id"]
        wait_for(lambda: api.get(f"/api/experiments/{job_id}").json(), lambda j: j["status"] == "running", 20)
    with LiveServer(tmp_path) as server:
        job = httpx.get(f"{server.url}/api/experiments/{job_id}").json()
        assert job["status"] == "interrupted" and job["finished"] is not None


def test_recording_survives_a_restart_and_a_crash_keeps_what_was_saved(tmp_path):
    with LiveServer(tmp_path, "--speed", "2") as server, server.client() as api:
        api.post("/api/start")
        rec = api.post("/api/recordings", json={"name": "walk"}).json()
        assert rec["active"] is True
        time.sleep(1.0)
        stopped = api.delete(f"/api/recordings/{rec['id']}").json()
        assert not stopped["active"] and stopped["rows"] > 20
        text = api.get(stopped["csv_url"]).text
    rows = list(csv.DictReader(io.StringIO(text)))
    assert len(rows) == stopped["rows"]
    assert {f"u_{m}" for m in MOTOR_NAMES} <= set(rows[0])
    steps = [int(r["step"]) for r in rows]
    assert steps == sorted(steps) and len(set(steps)) == len(steps)
    assert all(-1.0 <= float(r["u_TR0"]) <= 1.0 for r in rows)

    # Crash: kill -9 while a second recording runs; every row reported saved is still there.
    server = LiveServer(tmp_path, "--speed", "2").start()
    try:
        api = server.client()
        api.post("/api/start")
        live = api.post("/api/recordings", json={"name": "crash"}).json()
        reported = wait_for(lambda: api.get(f"/api/recordings/{live['id']}").json(), lambda r: r["rows"] > 10, 10)
        assert reported["rows"] > 10
        api.close()
    finally:
        server.kill()
    with LiveServer(tmp_path) as server:
        api = server.client()
        first = api.get(f"/api/recordings/{rec['id']}").json()
        assert first["rows"] == stopped["rows"]
        assert api.get(first["csv_url"]).text == text
        after = api.get(f"/api/recordings/{live['id']}").json()
        assert after["active"] is False and after["rows"] >= reported["rows"]
        assert len(api.get(after["csv_url"]).text.strip().splitlines()) == after["rows"] + 1
        api.close()
