"""``GET /api/experiments`` in pages, with or without results, and the pending-job cap under
concurrent requests, on a live server with real jobs."""

from __future__ import annotations

import concurrent.futures

from live_server import LiveServer, wait_for

from server.api.experiments import MAX_PENDING

TINY = {"name": "custom", "trials": 1, "settings": {"periods": [4, 4, 4], "distance_m": 0.02, "max_time_s": 2.0}}
SLOW = {"name": "custom", "settings": {"distance_m": 50.0, "max_time_s": 600.0}}


def test_the_list_is_paged_and_can_leave_results_out_and_the_cap_holds(tmp_path):
    with LiveServer(tmp_path) as server, server.client() as api:
        done_id = api.post("/api/experiments", json=TINY).json()["id"]
        done = wait_for(lambda: api.get(f"/api/experiments/{done_id}").json(), lambda j: j["status"] == "done", 90)
        assert done["status"] == "done" and done["result"] is not None

        with concurrent.futures.ThreadPoolExecutor(20) as pool:
            statuses = list(pool.map(lambda _: api.post("/api/experiments", json=SLOW).status_code, range(20)))
        assert sorted(statuses) == [202] * MAX_PENDING + [409] * (20 - MAX_PENDING)

        page = api.get("/api/experiments", params={"limit": 3})
        assert page.status_code == 200 and page.headers["X-Total-Count"] == str(MAX_PENDING + 1)
        jobs = page.json()
        assert len(jobs) == 3 and [j["created"] for j in jobs] == sorted((j["created"] for j in jobs), reverse=True)
        last = api.get("/api/experiments", params={"limit": 3, "offset": MAX_PENDING}).json()
        assert [j["id"] for j in last] == [done_id]  # the oldest, on the last page
        assert last[0]["result"] == done["result"]
        bare = api.get("/api/experiments", params={"offset": MAX_PENDING, "results": "false"}).json()
        assert bare[0]["result"] is None and bare[0]["trials_csv"] == done["trials_csv"]
        assert {k: v for k, v in bare[0].items() if k != "result"} == {k: v for k, v in done.items() if k != "result"}
        assert api.get("/api/experiments", params={"limit": 0}).status_code == 422


def test_a_failed_job_says_why_in_one_line_and_the_traceback_goes_to_the_log(tmp_path):
    with LiveServer(tmp_path) as server, server.client() as api:
        # A physical model the settings accept and the engine refuses when the trial opens it
        # (PyBullet does not model backlash).
        bad = {**TINY, "settings": {**TINY["settings"], "physics": {"servo.backlash_rad": 0.01}}}
        job_id = api.post("/api/experiments", json=bad).json()["id"]
        job = wait_for(lambda: api.get(f"/api/experiments/{job_id}").json(), lambda j: j["status"] == "failed", 90)
        assert job["status"] == "failed"
        assert job["error"].startswith("ValueError") and "backlash" in job["error"]
        assert "\n" not in job["error"] and "/" not in job["error"]
        assert "Traceback" in server.output()


def test_the_compensation_cap_holds_under_concurrent_requests(tmp_path):
    from server.api.compensate import MAX_PENDING as MAX_COMPENSATIONS

    slow = {"damage": {"LM": "lifted"}, "method": "sa", "budget": 2000, "base_period": 4}
    with LiveServer(tmp_path) as server, server.client() as api:
        with concurrent.futures.ThreadPoolExecutor(12) as pool:
            statuses = list(pool.map(lambda _: api.post("/api/compensate", json=slow).status_code, range(12)))
        assert sorted(statuses) == [202] * MAX_COMPENSATIONS + [409] * (12 - MAX_COMPENSATIONS)
