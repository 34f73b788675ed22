"""Job processes never outlive the server (server/jobs.py): killed with kill -9, the server
takes its running job and the job's workers with it; a restarted server ends what a
previous one left listed in its data directory. Real server, real job processes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from live_server import LiveServer
from test_experiment_cancel import job_processes, wait_until

from server.jobs import _start_time


def alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_a_job_and_its_workers_die_with_a_killed_server(tmp_path):
    server = LiveServer(tmp_path, "--experiment-workers", "2").start()
    try:
        with server.client() as api:
            job = api.post("/api/experiments", json={"name": "fig10", "trials": 50, "seed": 1}).json()["id"]
            assert wait_until(lambda: len(job_processes(server.process.pid)) >= 3, 30)  # the job + 2 workers
            pids = job_processes(server.process.pid)
    finally:
        server.kill()  # kill -9: no shutdown ran
    assert wait_until(lambda: not any(alive(pid) for pid in pids), 10), [p for p in pids if alive(p)]
    with LiveServer(tmp_path) as again, again.client() as api:  # the restarted server reports it
        assert api.get(f"/api/experiments/{job}").json()["status"] == "interrupted"
        assert list((tmp_path / "jobs").iterdir()) == []  # and forgot the stale listing


def test_a_restarted_server_ends_the_job_processes_a_previous_one_left(tmp_path):
    # A process in a group of its own, listed as a job the way server.jobs lists them.
    leftover = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"], start_new_session=True)
    try:
        registry = tmp_path / "jobs"
        registry.mkdir()
        wait_until(lambda: _start_time(leftover.pid), 5)
        (registry / str(leftover.pid)).write_text(_start_time(leftover.pid))
        (registry / "999999").write_text("12345")  # a listed process long gone: just forgotten
        with LiveServer(tmp_path):
            assert leftover.wait(10) == -9
            assert sorted(p.name for p in registry.iterdir()) == []
    finally:
        if leftover.poll() is None:
            leftover.kill()
            leftover.wait()
