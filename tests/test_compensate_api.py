"""``/api/compensate`` against a real ``hexapod-cpg serve`` (docs/compensation.md): a search job runs in
its own process with real PyBullet trials, reports progress, is applied to the live robot
through the command queue, and is cancelled with its processes stopped."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest
from live_server import LiveServer, wait_for

from server.robot_process import PROCESS_NAME

#: Short walks so a job takes seconds: the API is under test here, not the search.
SHORT_WALKS = {"distance_m": 0.2, "settle_s": 0.5, "warmup_updates": 300}


def job_processes(server_pid: int) -> list[int]:
    """Spawned multiprocessing children anywhere below the server (job and trial workers)."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            pid, rest = stat.read_text().split(" ", 1)
        except OSError:
            continue
        ppid = int(rest.rsplit(")", 1)[1].split()[1])
        children.setdefault(ppid, []).append(int(pid))
    found, todo = [], [server_pid]
    while todo:
        for child in children.get(todo.pop(), []):
            todo.append(child)
            try:
                if (b"spawn_main" in Path(f"/proc/{child}/cmdline").read_bytes()
                        and Path(f"/proc/{child}/comm").read_text().strip() != PROCESS_NAME):  # not the robot
                    found.append(child)
            except OSError:
                pass
    return found


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with LiveServer(tmp_path_factory.mktemp("compensate"), "--speed", "4", token="compensate-test-token") as s:
        yield s


def test_a_job_reports_progress_and_its_result_is_applied_live(server):
    with server.client() as api:
        api.post("/api/start").raise_for_status()
        api.put("/api/legs/RF/damage", json={"mode": "ctr_locked"}).raise_for_status()
        api.put("/api/legs/RH/damage", json={"mode": "ctr_locked"}).raise_for_status()
        assert api.get("/api/state").json()["network"] == 3
        # Damage defaults to the live robot's; 6 CPGs so applying visibly regroups the network.
        r = api.post("/api/compensate", json={"cpgs": 6, "method": "sa", "budget": 4, "settings": SHORT_WALKS})
        assert r.status_code == 202, r.text
        url = r.json()["url"]
        seen = []
        job = wait_for(lambda: seen.append(api.get(url).json()) or seen[-1], lambda j: j["status"] == "done", 90)
        assert job["status"] == "done", job
        assert job["request"]["damage"] == {"RF": "ctr_locked", "RH": "ctr_locked"} and job["request"]["base_period"] == 4
        assert any(j["status"] == "running" for j in seen)
        progress = [j["progress"] for j in seen]
        assert progress == sorted(progress) and job["progress"] == 1.0
        assert job["trials_done"] == job["result"]["trials"] >= 3
        best = job["best"]
        assert best["label"] == job["result"]["best"]["label"] and best["cost"] == job["result"]["best_cost"]
        before, after = job["result"]["before"], job["result"]["after"]
        assert before["setting"]["label"] == "4/s/s/s/s/s" and after["setting"]["label"] == best["label"]
        assert len(before["path"]) > 2 and len(after["path"]) > 2
        assert job["applied"] is None  # not asked to

        r = api.post(f"{url}/apply")
        assert r.status_code == 200, r.text
        assert r.json()["applied"].startswith("network of 6 CPGs")
        cpgs = api.get("/api/state").json()["cpgs"]
        assert [c["period"] for c in cpgs] == best["periods"]
        assert [c["synchronized"] for c in cpgs] == best["synchronized"]
        # The live robot kept walking beside the job.
        s = api.get("/api/state").json()
        assert s["running"] and s["loop"]["errors"] == 0


def test_a_cancelled_job_stops_with_its_best_so_far_and_its_processes(server):
    with server.client() as api:
        api.put("/api/network", json={"cpgs": 3}).raise_for_status()
        # 200 trials would take minutes even on short walks.
        r = api.post("/api/compensate", json={"damage": {"LM": "lifted"}, "method": "sa", "budget": 200, "settings": SHORT_WALKS})
        assert r.status_code == 202, r.text
        url = r.json()["url"]
        # A second job waits behind it; cancelled while queued it never starts.
        queued = api.post("/api/compensate", json={"damage": {"LM": "lifted"}, "method": "sa", "budget": 4}).json()["url"]
        assert api.delete(queued).json()["status"] == "cancelled"
        running = wait_for(lambda: api.get(url).json(), lambda j: j["trials_done"] >= 3, 60)
        assert running["status"] == "running" and 0 < running["progress"] < 1 and running["trials_total"] == 200
        assert running["best"] is not None
        assert job_processes(server.process.pid)
        cancelled = api.delete(url)
        assert cancelled.status_code == 200
        job = wait_for(lambda: api.get(url).json(), lambda j: j["status"] != "running", 60)
        assert job["status"] == "cancelled", job
        assert job["result"]["cancelled"] is True and job["progress"] < 1 and job["trials_done"] < 200
        assert job["result"]["before"]["setting"]["label"] == "4/s/s"
        assert job["best"]["label"] == job["result"]["best"]["label"]
        assert wait_for(lambda: job_processes(server.process.pid), lambda pids: not pids, 10) == []
        # The best so far can be applied too.
        assert api.post(f"{url}/apply").status_code == 200
        jobs = {j["id"]: j for j in api.get("/api/compensate").json()}
        assert jobs[queued.rsplit("/", 1)[1]]["trials_done"] == 0 and jobs[queued.rsplit("/", 1)[1]]["result"] is None
        assert jobs[url.rsplit("/", 1)[1]]["status"] == "cancelled"


def test_apply_true_applies_the_result_when_the_job_finishes(server):
    with server.client() as api:
        api.put("/api/network", json={"cpgs": 1}).raise_for_status()
        r = api.post("/api/compensate", json={"damage": {"RM": "unpowered"}, "method": "sa", "budget": 2, "apply": True,
                                              "base_period": 5, "settings": SHORT_WALKS})
        assert r.status_code == 202, r.text
        job = wait_for(lambda: api.get(r.json()["url"]).json(), lambda j: j["applied"] is not None or j["error"], 60)
        assert job["status"] == "done" and job["applied"].startswith("network of 3 CPGs"), job
        assert job["result"]["before"]["setting"]["label"] == "5/s/s"
        s = api.get("/api/state").json()
        assert s["network"] == 3 and [c["period"] for c in s["cpgs"]] == job["best"]["periods"]


@pytest.mark.parametrize(("body", "status", "where"), [
    ({"damage": {"XX": "ctr_locked"}}, 422, ["body", "damage", "XX", "[key]"]),
    ({"damage": {"RF": "bent"}}, 422, ["body", "damage", "RF"]),
    ({"damage": {}}, 422, ["body", "damage"]),
    ({"damage": {"RF": "lifted"}, "cpgs": 1}, 422, ["body", "cpgs"]),
    ({"damage": {"RF": "lifted"}, "method": "grid"}, 422, ["body", "method"]),
    ({"damage": {"RF": "lifted"}, "budget": 1}, 422, ["body", "budget"]),
    ({"damage": {"RF": "lifted"}, "base_period": 7}, 422, ["body", "base_period"]),
    ({"damage": {"RF": "lifted"}, "settings": {"distance_m": -1}}, 422, ["body", "settings", "distance_m"]),
    ({"damage": {"RF": "lifted"}, "settings": {"periods": [4, 4, 4]}}, 422, ["body", "settings", "periods"]),
    ({"damage": {"RF": "lifted"}, "settings": {"bogus": 1}}, 422, ["body", "settings"]),
    ({"damage": {"RF": "lifted"}, "aply": True}, 422, ["body", "aply"]),
])
def test_bad_requests_are_4xx_naming_the_field(server, body, status, where):
    with server.client() as api:
        r = api.post("/api/compensate", json=body)
        assert r.status_code == status, r.text
        assert r.json()["detail"][0]["loc"] == where


def test_no_damage_unknown_jobs_and_missing_token_are_refused(server):
    with server.client() as api:
        for leg in ("RF", "RM", "RH", "LF", "LM", "LH"):
            api.delete(f"/api/legs/{leg}/damage").raise_for_status()
        r = api.post("/api/compensate", json={})
        assert r.status_code == 409 and "no leg" in r.json()["detail"]
        assert api.get("/api/compensate/nope").status_code == 404
        assert api.delete("/api/compensate/nope").status_code == 404
        assert api.post("/api/compensate/nope/apply").status_code == 404
        url = api.post("/api/compensate", json={"damage": {"RF": "lifted"}, "method": "sa", "budget": 2,
                                              "settings": SHORT_WALKS}).json()["url"]
        assert httpx.post(f"{server.url}/api/compensate", json={"damage": {"RF": "lifted"}}).status_code == 401
        assert httpx.delete(f"{server.url}{url}").status_code == 401
        assert httpx.post(f"{server.url}{url}/apply").status_code == 401
        assert httpx.get(f"{server.url}{url}").status_code == 200  # reads are open
        api.delete(url).raise_for_status()
        assert wait_for(lambda: api.get(url).json(), lambda j: j["status"] == "cancelled", 60)["status"] == "cancelled"


def test_stopping_the_server_stops_a_running_job_and_its_workers(tmp_path):
    server = LiveServer(tmp_path, "--experiment-workers", "2").start()
    try:
        with server.client() as api:
            url = api.post("/api/compensate", json={"damage": {"RF": "lifted"}, "method": "sa", "budget": 200,
                                                    "settings": SHORT_WALKS}).json()["url"]
            wait_for(lambda: api.get(url).json(), lambda j: j["trials_done"] >= 3, 60)
        pids = job_processes(server.process.pid)
        assert len(pids) == 3  # the job process and its two trial workers
        assert server.stop() == 0
    finally:
        server.kill()

    def alive(pid: int) -> bool:
        try:
            return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
        except OSError:
            return False

    assert wait_for(lambda: [p for p in pids if alive(p)], lambda left: not left, 10) == []
