"""Background jobs of the control server: a queue worked through by one thread, each job
in its own spawned process (experiments: docs/api.md; compensation: docs/compensation.md).

A job process never shares the live loop's interpreter: it reports over a multiprocessing
queue (``("progress", value)`` as often as it likes, then ``("done", result)`` or
``("failed", "Type: message")``, its traceback in the server's log), and it makes its own
process group, so stopping it also stops the worker processes it fanned out to.

A job never outlives the server: it watches its parent and, the moment the server is gone
(kill -9, a crash), kills its whole group, workers included. And every job process is
listed in the data directory (:func:`use_registry`) while it runs, so a restarted server
ends whatever a previous one left there.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import queue
import signal
import threading
import time
import traceback
from pathlib import Path
from typing import Any, Callable

log = logging.getLogger(__name__)

#: How often a job process looks whether the server is still there.
PARENT_CHECK_S = 0.5
#: Nice value of job processes and their workers (inherited): below the server's.
JOB_NICE = 5

_registry: Path | None = None
"""Where running job processes are listed (one file per pid, holding its start time)."""


def use_registry(directory: Path) -> int:
    """List job processes in ``directory`` from now on, after ending (SIGKILL, with their
    workers) the ones a previous server listed there and left running; returns how many."""
    global _registry
    directory.mkdir(parents=True, exist_ok=True)
    ended = 0
    for entry in directory.iterdir():
        if entry.name.isdigit() and _start_time(int(entry.name)) == entry.read_text():
            log.warning("ending job process %s left by a previous server, with its workers", entry.name)
            try:
                os.killpg(int(entry.name), signal.SIGKILL)
                ended += 1
            except ProcessLookupError:
                pass
        entry.unlink()
    _registry = directory
    return ended


def _start_time(pid: int) -> str | None:
    """The process's start time since boot (Linux), so a reused pid is not mistaken for it."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return None


def _watch_parent(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(PARENT_CHECK_S)
    os.killpg(0, signal.SIGKILL)  # the server is gone: the job, its workers, all of the group


def _process_main(work: Callable[..., Any], args: tuple, messages: multiprocessing.Queue, parent_pid: int) -> None:
    """Entry point of a job process: ``work(*args, report=...)`` returns the result."""
    os.setpgrp()  # its own process group, so stopping the job also stops its workers
    try:
        os.setpriority(os.PRIO_PROCESS, 0, JOB_NICE)  # batch work: after the control path and the API
    except (AttributeError, OSError):
        pass
    threading.Thread(target=_watch_parent, args=(parent_pid,), name="watch-server", daemon=True).start()
    try:
        messages.put(("done", work(*args, report=lambda value: messages.put(("progress", value)))))
    except BaseException as e:  # noqa: BLE001 - report every failure to the server
        traceback.print_exc()  # to the server's log; the job's record gets one line
        messages.put(("failed", one_line(e)))


def one_line(error: BaseException, limit: int = 300) -> str:
    """``Type: message`` on one line, at most ``limit`` characters: what a job record shows."""
    text = " ".join(f"{type(error).__name__}: {error}".split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


def stop_process_group(process: multiprocessing.Process) -> None:
    """SIGTERM the job and its workers, SIGKILL what is still there after 5 s."""
    try:
        os.killpg(process.pid, signal.SIGTERM)
    except ProcessLookupError:
        process.terminate()  # it has not made its own group yet: it has no workers either
    process.join(5.0)
    if process.is_alive():
        process.kill()
        process.join(2.0)


class JobProcess:
    """``work`` (a picklable top-level function) run in a spawned process.

    ``run`` blocks until the job ends, handing each progress value to ``on_progress``; it
    stops the process when ``should_stop()`` turns true. Returns ``("done", result)``,
    ``("failed", one line)`` or None when the process ended (or was stopped) without a word;
    ``exitcode`` tells how it ended.
    """

    def __init__(self, work: Callable[..., Any], args: tuple, name: str, context=None):
        self.context = context or multiprocessing.get_context("spawn")
        self.messages = self.context.Queue()
        self.process = self.context.Process(target=_process_main, args=(work, args, self.messages, os.getpid()),
                                            name=name)

    @property
    def exitcode(self) -> int | None:
        return self.process.exitcode

    def run(self, on_progress: Callable[[Any], None], should_stop: Callable[[], bool]) -> tuple[str, Any] | None:
        self.process.start()
        listed = _registry / str(self.process.pid) if _registry is not None else None
        if listed is not None:
            listed.write_text(_start_time(self.process.pid) or "")
        try:
            return self._follow(on_progress, should_stop)
        finally:
            if listed is not None:
                listed.unlink(missing_ok=True)

    def _follow(self, on_progress: Callable[[Any], None], should_stop: Callable[[], bool]) -> tuple[str, Any] | None:
        outcome: tuple[str, Any] | None = None
        while outcome is None:
            if should_stop():
                stop_process_group(self.process)
                break
            try:
                kind, value = self.messages.get(timeout=0.5)
            except queue.Empty:
                if not self.process.is_alive():
                    break
                continue
            if kind == "progress":
                on_progress(value)
            else:
                outcome = (kind, value)
        self.process.join(5.0)
        return outcome


class JobQueue:
    """Runs queued job ids one at a time in a thread (2 cores: one job beside the live
    loop is enough). ``run_job(job_id)`` does the work; an exception it raises is handed to
    ``on_error(job_id, exc)`` and the queue goes on."""

    def __init__(self, name: str, run_job: Callable[[str], None], on_error: Callable[[str, Exception], None]):
        self.run_job, self.on_error = run_job, on_error
        self.stopping = threading.Event()
        self._jobs: queue.SimpleQueue[str | None] = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def put(self, job_id: str) -> None:
        self._jobs.put(job_id)

    def close(self, timeout_s: float = 15.0) -> None:
        """Stop the running job (its ``should_stop`` sees ``stopping``) and the thread."""
        self.stopping.set()
        self._jobs.put(None)
        self._thread.join(timeout_s)

    def _run(self) -> None:
        while (job_id := self._jobs.get()) is not None and not self.stopping.is_set():
            try:
                self.run_job(job_id)
            except Exception as e:  # noqa: BLE001 - one broken job must not stop the queue
                log.exception("job %s failed", job_id)
                try:
                    self.on_error(job_id, e)
                except Exception:  # noqa: BLE001 - e.g. a full disk refuses the failure too
                    log.exception("could not record the failure of job %s", job_id)
