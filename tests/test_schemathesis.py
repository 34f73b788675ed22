"""Property-based fuzzing of the REST API from its own OpenAPI schema (docs/api.md): no input
yields a 5xx, responses match the schema, and the control loop still steps afterwards."""

from __future__ import annotations

import time

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from live_server import LiveServer
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import response_schema_conformance, status_code_conformance


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with LiveServer(tmp_path_factory.mktemp("fuzz"), "--speed", "2") as s:
        httpx.post(f"{s.url}/api/start")
        yield s


@pytest.fixture(scope="module")
def api_schema(server):
    return schemathesis.openapi.from_url(f"{server.url}/openapi.json")


# Every operation, POST /api/experiments too: valid bodies queue real jobs (one runs at a
# time, at most 8 pending; the server stops them when it stops).
schema = schemathesis.pytest.from_fixture("api_schema")


@schema.parametrize()
@settings(max_examples=12, deadline=None, suppress_health_check=list(HealthCheck))
def test_no_input_yields_a_server_error(case, server):
    case.call_and_validate(base_url=server.url, timeout=10,
                           checks=[not_a_server_error, status_code_conformance, response_schema_conformance])


def test_the_loop_still_steps_after_the_fuzzing(server):
    # Undo what the fuzzing may have left: a latched e-stop, a crawling speed.
    httpx.delete(f"{server.url}/api/estop")
    assert httpx.put(f"{server.url}/api/speed", json={"speed": 2}).status_code == 200
    assert httpx.post(f"{server.url}/api/start").status_code == 200
    before = httpx.get(f"{server.url}/api/state").json()
    time.sleep(0.5)
    after = httpx.get(f"{server.url}/api/state").json()
    assert after["running"] and after["step"] > before["step"]
    assert after["loop"]["errors"] == 0
    assert httpx.get(f"{server.url}/api/health").json()["status"] == "ok"
