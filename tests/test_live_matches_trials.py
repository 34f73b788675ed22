"""The live robot is the trials' robot: a compensation found by the search, applied and walked
again from the origin through the REST API, ends where the same setting's seeded trials end,
within their spread (docs/compensation.md; the live server runs the same physical model and
numerics as every trial, docs/simulation.md)."""

from __future__ import annotations

import statistics

from live_server import LiveServer, wait_for

FIG13_DAMAGE = {"RH": "ctr_locked", "LM": "ctr_locked"}
#: The live walk is measured from its reset, so the trials are too (no settle walk first).
FROM_THE_ORIGIN = {"settle_s": 0.0, "distance_m": 1.0}


def test_a_found_compensation_walks_live_as_its_trials_predicted(tmp_path):
    with LiveServer(tmp_path, "--speed", "max", "--experiment-workers", "2") as server, server.client() as api:
        for leg, mode in FIG13_DAMAGE.items():
            api.put(f"/api/legs/{leg}/damage", json={"mode": mode}).raise_for_status()
        r = api.post("/api/compensate", json={"cpgs": 3, "method": "sa", "budget": 4,
                                              "settings": {**FROM_THE_ORIGIN, "warmup_updates": 1200}})
        assert r.status_code == 202, r.text
        job = wait_for(lambda: api.get(r.json()["url"]).json(), lambda j: j["status"] == "done", 300)
        assert job["status"] == "done", job
        best = job["best"]
        # The prediction: the found setting's walk over five perturbed robots.
        trials = api.post("/api/experiments", json={"name": "custom", "trials": 5, "seed": 0, "settings": {
            "periods": best["periods"], "synchronized": best["synchronized"][1:], "damage": FIG13_DAMAGE,
            **FROM_THE_ORIGIN}})
        assert trials.status_code == 202, trials.text
        done = wait_for(lambda: api.get(f"/api/experiments/{trials.json()['id']}").json(),
                        lambda j: j["status"] == "done", 600)
        predicted = [t["lateral_deviation_m"] for t in done["result"]["trials"]]
        assert all(t["arrived"] for t in done["result"]["trials"]), done["result"]["trials"]

        # Apply and walk again from the origin, as the dashboard's button does.
        assert api.post(f"{r.json()['url']}/apply").status_code == 200
        assert api.post("/api/reset").status_code == 200
        assert api.post("/api/start").status_code == 200
        state = wait_for(lambda: api.get("/api/state").json(),
                         lambda s: (s["odometry"] or {}).get("distance_m", 0) >= FROM_THE_ORIGIN["distance_m"], 300)
        api.post("/api/pause")
        odometry = state["odometry"]
        # The live odometry measures at 2 m; interpolate its path at the trials' distance.
        path = api.get("/api/trajectory").json()["points"]
        live = _lateral_at(path, FROM_THE_ORIGIN["distance_m"])
        mean, sd = statistics.mean(predicted), statistics.stdev(predicted)
        assert abs(live - mean) <= max(3 * sd, 0.03), (live, predicted, odometry)


def _lateral_at(points: list[list[float]], along_m: float) -> float:
    """y where the path (world x, y from the reset at the origin, heading +x) first reaches x."""
    for (x0, y0), (x1, y1) in zip(points, points[1:]):
        if x1 >= along_m > x0:
            return y0 + (y1 - y0) * (along_m - x0) / (x1 - x0)
    raise AssertionError(f"the path never reached {along_m} m: {points[-3:]}")
