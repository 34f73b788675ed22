"""Property-based fuzzing of the REST API from its own OpenAPI schema (docs/api.md), with
every schemathesis check (``schemathesis run --checks all``) on a server with a token and
a bounded number of examples per operation: no input yields a 5xx, the server accepts what
its schema allows and refuses what it does not, auth is enforced, ``Allow`` and OPTIONS
tell the truth, responses match the schema; and the control loop still steps afterwards.

Left out, each for a stated reason:

- ``use_after_free``: ``DELETE`` on a recording or a job *ends* it and keeps its record
  (what it recorded stays downloadable, docs/api.md), so it is still there afterwards.
- ``positive_data_acceptance`` on ``POST /api/experiments`` and ``POST /api/compensate``:
  their settings are trial settings (engine, numerics, physics overrides, …), checked by
  server.experiments field by field and valid only in combination (an experiment named, a
  physical spec that stays positive); the schema cannot say which.
"""

from __future__ import annotations

import time

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from live_server import LiveServer
from schemathesis.checks import CHECKS, load_all_checks, positive_data_acceptance, use_after_free

TOKEN = "fuzzing-token-123"
load_all_checks()
ALL_CHECKS = list(CHECKS.get_all())  # what `schemathesis run --checks all` runs


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with LiveServer(tmp_path_factory.mktemp("fuzz"), "--speed", "2", token=TOKEN) as s:
        httpx.post(f"{s.url}/api/start", headers=s.headers)
        yield s


@pytest.fixture(scope="module")
def api_schema(server):
    return schemathesis.openapi.from_url(f"{server.url}/openapi.json")


# Every operation, POST /api/experiments too: valid bodies queue real jobs (one runs at a
# time, at most 8 pending; the server stops them when it stops).
schema = schemathesis.pytest.from_fixture("api_schema")


@schema.parametrize()
@settings(max_examples=12, deadline=None, suppress_health_check=list(HealthCheck))
def test_every_check_holds(case, server):
    excluded = [use_after_free]
    if (case.method, case.path) in {("POST", "/api/experiments"), ("POST", "/api/compensate")}:
        excluded.append(positive_data_acceptance)
    case.call_and_validate(base_url=server.url, timeout=10, headers=server.headers, checks=ALL_CHECKS,
                           excluded_checks=excluded)


def test_the_loop_still_steps_after_the_fuzzing(server):
    # Undo what the fuzzing may have left: a latched e-stop, a crawling speed.
    with server.client() as api:
        api.delete("/api/estop")
        assert api.put("/api/speed", json={"speed": 2}).status_code == 200
        assert api.post("/api/start").status_code == 200
        before = api.get("/api/state").json()
        time.sleep(0.5)
        after = api.get("/api/state").json()
        assert after["running"] and after["step"] > before["step"]
        assert after["loop"]["errors"] == 0
        assert api.get("/api/health").json()["status"] == "ok"


def test_options_names_every_method_of_a_path(server):
    r = httpx.options(f"{server.url}/api/estop")
    assert r.status_code == 204 and r.headers["allow"] == "DELETE, OPTIONS, POST"
    r = httpx.put(f"{server.url}/api/estop", headers=server.headers)
    assert r.status_code == 405 and r.headers["allow"] == "DELETE, OPTIONS, POST"
    assert httpx.options(f"{server.url}/api/recordings/abc.csv").headers["allow"] == "GET, OPTIONS"
