"""The e-stop always wins (design.md: the safety path waits for nothing): the robot walks at
``--speed max`` with 10 recordings and 30 WebSocket + 30 REST readers, and a REST e-stop is
acknowledged and shows in telemetry within 100 ms, ``GET /api/state`` p99 stays within
100 ms; at speed 1 under the same load the loop's start jitter p99 stays within 5 ms.
The measurement is tests/control_path.py (also benchmarks/bench_control_path.py).
The robot process never outlives the server."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from control_path import measure
from live_server import LiveServer, wait_for

from server.robot_process import PROCESS_NAME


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


def test_the_robot_process_ends_with_the_server(tmp_path):
    server = LiveServer(tmp_path).start()
    try:
        robot = wait_for(lambda: robot_processes(server.process.pid), bool, 10)
        assert len(robot) == 1
    finally:
        server.kill()  # kill -9: no shutdown, the robot process only sees its pipe close
    assert wait_for(lambda: Path(f"/proc/{robot[0]}").exists(), lambda alive: not alive, 15) is False


def robot_processes(server_pid: int) -> list[int]:
    """The server's children named as the robot process."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
            if ppid == server_pid and (stat.parent / "comm").read_text().strip() == PROCESS_NAME:
                found.append(int(stat.parent.name))
        except (OSError, ValueError):
            continue
    return found


def real_time_allowed() -> bool:
    probe = "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))"
    return subprocess.run([sys.executable, "-c", probe], capture_output=True).returncode == 0


def python_threads(pid: int) -> list[tuple[int, int]]:
    """(policy, real-time priority) of the robot process's Python threads: those named as the
    process (threads take their creator's name; numpy's BLAS thread predates the name)."""
    found = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            if (task / "comm").read_text().strip() == PROCESS_NAME:
                fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
                found.append((int(fields[38]), int(fields[37])))
        except (OSError, ValueError):
            continue
    return sorted(found)


@pytest.mark.skipif(not real_time_allowed(), reason="real-time scheduling needs root or CAP_SYS_NICE")
def test_the_robot_process_threads_run_real_time_below_the_paced_loop(tmp_path):
    # The loop waits for any of them when it hands it the GIL (docs/api.md, "Control server API").
    fifo, other = os.SCHED_FIFO, os.SCHED_OTHER
    paced = [(fifo, 9), (fifo, 9), (fifo, 10)]  # the command reader, the frame sender, the loop
    with LiveServer(tmp_path) as server, server.client() as api:
        (robot,) = robot_processes(server.process.pid)
        assert wait_for(lambda: python_threads(robot), lambda t: t == paced, 10) == paced
        api.put("/api/speed", json={"speed": None}).raise_for_status()  # unpaced: nothing is real-time
        assert wait_for(lambda: python_threads(robot), lambda t: t == [(other, 0)] * 3, 10) == [(other, 0)] * 3
        api.put("/api/speed", json={"speed": 1}).raise_for_status()
        assert wait_for(lambda: python_threads(robot), lambda t: t == paced, 10) == paced


def test_a_dead_robot_process_is_reported_and_commands_are_refused(tmp_path):
    with LiveServer(tmp_path) as server, server.client() as api:
        (robot,) = robot_processes(server.process.pid)
        os.kill(robot, signal.SIGKILL)
        health = wait_for(lambda: api.get("/api/health").json(), lambda h: h["status"] == "degraded", 10)
        assert health["reason"] == "the control loop has stopped"
        refused = api.post("/api/start")
        assert refused.status_code == 503 and "stopped" in refused.json()["detail"]
        assert api.get("/api/state").status_code == 200  # the last state stays readable
