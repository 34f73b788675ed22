"""Cancelling experiment jobs on a real server: a queued job never runs, a running one's
processes (the job and its workers) are stopped (docs/api.md)."""

from __future__ import annotations

import os
import time
from pathlib import Path

from live_server import LiveServer


def job_processes(server_pid: int) -> list[int]:
    """Descendants of the server in a process group of their own: a job and its workers."""
    children: dict[int, list[int]] = {}
    groups: dict[int, int] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue  # gone meanwhile
        pid = int(stat.parent.name)
        children.setdefault(int(fields[1]), []).append(pid)
        groups[pid] = int(fields[2])
    own_group = os.getpgid(server_pid)
    found, todo = [], list(children.get(server_pid, []))
    while todo:
        pid = todo.pop()
        todo += children.get(pid, [])
        if groups.get(pid) not in (None, own_group):
            found.append(pid)
    return found


def wait_until(predicate, timeout_s: float):
    deadline = time.monotonic() + timeout_s
    while not (value := predicate()) and time.monotonic() < deadline:
        time.sleep(0.1)
    return value


def test_cancel_stops_a_running_job_and_drops_a_queued_one(tmp_path):
    with LiveServer(tmp_path, "--experiment-workers", "2") as server, server.client() as api:
        long_job = {"name": "fig10", "trials": 50, "seed": 1}
        running = api.post("/api/experiments", json=long_job).json()["id"]
        queued = api.post("/api/experiments", json=long_job).json()["id"]
        assert wait_until(lambda: api.get(f"/api/experiments/{running}").json()["status"] == "running", 10)
        assert wait_until(lambda: len(job_processes(server.process.pid)) >= 3, 30)  # the job + 2 workers

        reply = api.delete(f"/api/experiments/{queued}")
        assert reply.status_code == 200 and reply.json()["status"] == "cancelled"

        reply = api.delete(f"/api/experiments/{running}")
        assert reply.status_code == 200 and reply.json()["status"] == "cancelled"
        assert job_processes(server.process.pid) == []
        time.sleep(1.0)  # the queue went on: the cancelled job was skipped, nothing started
        assert job_processes(server.process.pid) == []
        assert api.get(f"/api/experiments/{queued}").json()["status"] == "cancelled"

        again = api.delete(f"/api/experiments/{running}")
        assert again.status_code == 409 and "cancelled" in again.json()["detail"]
        assert api.delete("/api/experiments/nope").status_code == 404
        # Cancelled jobs do not count as pending: new ones are accepted and run.
        fresh = api.post("/api/experiments", json=long_job).json()["id"]
        assert wait_until(lambda: api.get(f"/api/experiments/{fresh}").json()["status"] == "running", 10)
        assert api.delete(f"/api/experiments/{fresh}").json()["status"] == "cancelled"
