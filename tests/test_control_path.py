"""The e-stop always wins (design.md: the safety path waits for nothing): the robot walks at
``--speed max`` with 10 recordings and 30 WebSocket + 30 REST readers, and a REST e-stop is
acknowledged and shows in telemetry within 100 ms, ``GET /api/state`` p99 stays within
100 ms; at speed 1 under the same load the loop's start jitter p99 stays within 5 ms.
The measurement is tests/control_path.py (also benchmarks/bench_control_path.py)."""

from __future__ import annotations

import pytest
from control_path import measure
from live_server import LiveServer


@pytest.mark.parametrize("speed", ["max", "1"])
def test_estop_and_state_answer_in_time_under_load(tmp_path, speed):
    with LiveServer(tmp_path, "--speed", speed) as server:
        r = measure(server, recordings=10, readers=30, duration_s=8.0, estops=4)
    assert r["loop_errors"] == 0 and r["rows_min"] > 0 and r["frames_min"] > 0
    assert max(r["estop_ack_ms"]) <= 100, r
    assert max(r["estop_seen_ms"]) <= 100, r
    assert r["state_ms_p99"] <= 100, r
    if speed == "1":
        assert r["loop_jitter_ms_p99"] <= 5, r
