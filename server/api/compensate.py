"""``/api/compensate``: leg-damage compensation as background jobs (docs/compensation.md).

A job runs ``server.compensation.compensate`` in its own process (``server.jobs``), which
measures candidates in headless simulated trials of the live robot's damage on a local
worker pool; the live robot is not touched until the best setting is applied, and then
only through the session's command queue, between two updates. Job records are kept in
memory (they hold a search's progress, best-so-far and result; a restart forgets them).

The runner is started and stopped by this router's lifespan, which FastAPI nests inside
the app's: it stops (and its job process with it) before the session does.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import threading
import time
import uuid
from dataclasses import fields
from typing import TYPE_CHECKING, Any, Callable

from fastapi import APIRouter, Depends, FastAPI, HTTPException, Request

from server.api.deps import COMMAND_TIMEOUT_S, MUTATION_RESPONSES, get_session, require_token, run_command
from server.jobs import JobProcess, JobQueue
from server.schemas import CompensateCreate, CompensationCreated, CompensationInfo, JobStatus
from server.robot_process import RemoteCommand, RobotProcess
from server.session import CommandError

if TYPE_CHECKING:
    from server.experiments import TrialSettings

#: Jobs waiting or running at most; more is refused (409) rather than queued for hours.
MAX_PENDING = 4
#: After a cancel the search stops at its next batch and walks the uncompensated setting
#: once more; a job process still running this long after the cancel is stopped.
CANCEL_GRACE_S = 60.0
#: Finished jobs kept in memory (each holds its walks' paths); older ones are forgotten.
KEEP_FINISHED = 50
#: Settings the search itself sets per trial.
SEARCH_SETS = ("n_cpgs", "periods", "synchronized", "damage")


def trial_base(settings: dict[str, Any]) -> "TrialSettings":
    """The TrialSettings every trial starts from; ValueError naming the bad field."""
    from server.experiments import TrialSettings

    for name in SEARCH_SETS:
        if name in settings:
            raise ValueError(f"settings.{name}: set by the search, not by the request")
    return TrialSettings.from_dict(settings)


def _compensation_work(request: dict, workers: int, cancel, report: Callable[[Any], None]) -> dict:
    """The work of a job process (see server.jobs)."""
    from server.compensation import compensate

    def progress(done, total, best, cost):
        report({"done": done, "total": total, "best": best.to_dict() if best else None,
                "cost": cost if math.isfinite(cost) else None})

    result = compensate(
        request["damage"], n_cpgs=request["cpgs"], method=request["method"], base_period=request["base_period"],
        budget=request["budget"], seed=request["seed"], workers=workers, base=trial_base(request["settings"]),
        progress=progress, cancel=cancel,
    )
    return result.to_dict()


def apply_command(session: RobotProcess, best: dict) -> RemoteCommand:
    """One loop command: the network regrouped to the setting's CPGs, then every CPG's
    period and every client's M-neuron (amosii.md §5), all between the same two updates."""
    periods, synchronized = best["periods"], best["synchronized"]
    return session.cmd_sequence(
        session.cmd_set_network(len(periods)),
        *(session.cmd_set_cpg(i, p, True, s if i > 0 else None) for i, (p, s) in enumerate(zip(periods, synchronized))))


class CompensationRunner:
    """In-memory job records, worked through one at a time by a JobQueue."""

    def __init__(self, session: RobotProcess, workers: int):
        self.session = session
        self.workers = workers
        self._jobs: dict[str, dict[str, Any]] = {}
        self._lock = threading.Lock()
        self._context = multiprocessing.get_context("spawn")
        self._queue = JobQueue("compensation", self._run_job, self._job_failed)

    def jobs(self) -> list[dict[str, Any]]:
        with self._lock:
            return [dict(job) for job in sorted(self._jobs.values(), key=lambda j: j["created"], reverse=True)]

    def job(self, job_id: str) -> dict[str, Any] | None:
        with self._lock:
            job = self._jobs.get(job_id)
            return dict(job) if job else None

    def submit(self, request: dict[str, Any]) -> str | None:
        """Queue a job; None when MAX_PENDING are queued or running (counted with the insert
        under one lock, so concurrent requests cannot pass the cap)."""
        job_id = uuid.uuid4().hex[:12]
        with self._lock:
            if sum(j["status"] in (JobStatus.QUEUED, JobStatus.RUNNING) for j in self._jobs.values()) >= MAX_PENDING:
                return None
            finished = sorted((j for j in self._jobs.values() if j["finished"] is not None), key=lambda j: j["created"])
            for old in finished[: max(0, len(finished) - KEEP_FINISHED + 1)]:
                del self._jobs[old["id"]]
            self._jobs[job_id] = {
                "id": job_id, "status": JobStatus.QUEUED, "progress": 0.0, "trials_done": 0, "trials_total": 0,
                "best": None, "request": request, "created": time.time(), "finished": None, "error": None,
                "result": None, "applied": None, "cancel": self._context.Event(), "cancelled_at": None,
            }
        self._queue.put(job_id)
        return job_id

    def cancel(self, job_id: str) -> None:
        """A queued job is cancelled at once; a running one at its search's next batch."""
        with self._lock:
            job = self._jobs[job_id]
            if job["status"] == JobStatus.QUEUED:
                job.update(status=JobStatus.CANCELLED, finished=time.time())
            elif job["status"] == JobStatus.RUNNING and job["cancelled_at"] is None:
                job["cancelled_at"] = time.monotonic()
                job["cancel"].set()

    def close(self) -> None:
        self._queue.close()

    def _update(self, job_id: str, **values: Any) -> None:
        with self._lock:
            self._jobs[job_id].update(values)

    def _job_failed(self, job_id: str, error: Exception) -> None:
        self._update(job_id, status=JobStatus.FAILED, error=str(error), finished=time.time())

    def _progress(self, job_id: str, report: dict[str, Any]) -> None:
        best = {**report["best"], "cost": report["cost"]} if report["best"] else None
        total = max(report["total"], 1)
        self._update(job_id, trials_done=report["done"], trials_total=report["total"],
                     progress=min(1.0, report["done"] / total), best=best)

    def _should_stop(self, job_id: str) -> bool:
        cancelled_at = self._jobs[job_id]["cancelled_at"]
        late = cancelled_at is not None and time.monotonic() - cancelled_at > CANCEL_GRACE_S
        return self._queue.stopping.is_set() or late

    def _run_job(self, job_id: str) -> None:
        with self._lock:
            job = self._jobs[job_id]
            if job["status"] != JobStatus.QUEUED:  # cancelled while it waited
                return
            job["status"] = JobStatus.RUNNING
        process = JobProcess(_compensation_work, (job["request"], self.workers, job["cancel"]),
                             name=f"compensation-{job_id}", context=self._context)
        outcome = process.run(lambda report: self._progress(job_id, report), lambda: self._should_stop(job_id))
        now = time.time()
        if outcome is None:
            stopped = self._jobs[job_id]["cancelled_at"] is not None
            self._update(job_id, status=JobStatus.CANCELLED if stopped else JobStatus.FAILED,
                         finished=now, error=None if stopped else f"the job process ended with exit code {process.exitcode}")
        elif outcome[0] == "failed":
            self._update(job_id, status=JobStatus.FAILED, error=outcome[1], finished=now)
        else:
            result = outcome[1]
            best = {**result["best"], "cost": result["best_cost"]} if result["best"] else None
            status = JobStatus.CANCELLED if result["cancelled"] else JobStatus.DONE
            self._update(job_id, status=status, progress=1.0 if status == JobStatus.DONE else job["progress"],
                         trials_done=result["trials"], best=best, result=result, finished=now)
            if job["request"]["apply"] and status == JobStatus.DONE and best:
                self._apply_when_done(job_id, best)

    def record_applied(self, job_id: str, detail: str) -> None:
        self._update(job_id, applied=detail)

    def _apply_when_done(self, job_id: str, best: dict[str, Any]) -> None:
        """``apply: true``: from the runner thread, which waits for the loop like a request."""
        future = self.session.submit(apply_command(self.session, best))
        try:
            self.record_applied(job_id, future.result(COMMAND_TIMEOUT_S))
        except (CommandError, TimeoutError) as e:
            future.cancel()
            self._update(job_id, error=f"the result could not be applied: {e}")


@contextlib.asynccontextmanager
async def _lifespan(app: FastAPI):
    runner = CompensationRunner(app.state.session, app.state.settings.experiment_workers or 2)
    app.state.compensation = runner
    try:
        yield
    finally:
        runner.close()


router = APIRouter(prefix="/api/compensate", tags=["compensation"], lifespan=_lifespan)


def _runner(request: Request) -> CompensationRunner:
    return request.app.state.compensation


def _info(job: dict[str, Any]) -> CompensationInfo:
    return CompensationInfo(**{k: v for k, v in job.items() if k in CompensationInfo.model_fields})


def _job(runner: CompensationRunner, job_id: str) -> dict[str, Any]:
    job = runner.job(job_id)
    if job is None:
        raise HTTPException(404, f"no compensation job {job_id!r}")
    return job


def _unprocessable(loc: list[str], message: str) -> HTTPException:
    return HTTPException(422, [{"loc": ["body", *loc], "msg": message, "type": "value_error"}])


def _settings_error(error: ValueError) -> HTTPException:
    """422 at settings.<field> when the message names a trial setting ("distance_m: ...")."""
    from server.experiments import TrialSettings

    name = str(error).split(":", 1)[0].removeprefix("settings.")
    return _unprocessable(["settings", name] if name in {f.name for f in fields(TrialSettings)} else ["settings"], str(error))


@router.post("", status_code=202, response_model=CompensationCreated, dependencies=[Depends(require_token)],
             responses={**MUTATION_RESPONSES, 409: {"description": "no damage to compensate, the live master at no gait period, or too many jobs pending"}})
def create(body: CompensateCreate, runner: CompensationRunner = Depends(_runner),
           session: RobotProcess = Depends(get_session)) -> CompensationCreated:
    """Start a search for CPG settings that walk the damaged robot straight; returns its id at once."""
    from server.compensation.space import PERIODS

    try:
        trial_base(body.settings)
    except ValueError as e:
        raise _settings_error(e) from None
    live = session.latest
    damage = body.damage if body.damage is not None else {leg: mode for leg, mode in live.damage.items() if mode}
    if not damage:
        raise HTTPException(409, "no leg of the live robot is damaged: give damage, e.g. {\"RF\": \"ctr_locked\"}")
    base_period = body.base_period or live.cpgs[0]["period"]
    if base_period not in PERIODS:
        # The live state, not the request, is what does not fit: a conflict.
        raise HTTPException(409, f"the live master's period {base_period} is no gait period "
                                 f"({', '.join(map(str, PERIODS))}); give base_period")
    request = {
        "damage": {leg: getattr(mode, "value", mode) for leg, mode in sorted(damage.items())},
        "cpgs": body.cpgs, "method": body.method.value, "budget": body.budget, "seed": body.seed,
        "base_period": base_period, "settings": body.settings, "apply": body.apply,
    }
    job_id = runner.submit(request)
    if job_id is None:
        raise HTTPException(409, f"{MAX_PENDING} compensation jobs are already queued or running; wait or cancel one")
    return CompensationCreated(id=job_id, url=f"/api/compensate/{job_id}")


@router.get("", response_model=list[CompensationInfo])
def list_all(runner: CompensationRunner = Depends(_runner)) -> list[CompensationInfo]:
    """Every job since the server started, newest first."""
    return [_info(job) for job in runner.jobs()]


@router.get("/{job_id}", response_model=CompensationInfo, responses={404: {"description": "no such job"}})
def get_one(job_id: str, runner: CompensationRunner = Depends(_runner)) -> CompensationInfo:
    return _info(_job(runner, job_id))


@router.delete("/{job_id}", response_model=CompensationInfo, dependencies=[Depends(require_token)],
               responses={**MUTATION_RESPONSES, 404: {"description": "no such job"}})
def cancel(job_id: str, runner: CompensationRunner = Depends(_runner)) -> CompensationInfo:
    """Cancel: the search stops at its next batch and reports the best so far."""
    _job(runner, job_id)
    runner.cancel(job_id)
    return _info(_job(runner, job_id))


@router.post("/{job_id}/apply", response_model=CompensationInfo, dependencies=[Depends(require_token)],
             responses={**MUTATION_RESPONSES, 404: {"description": "no such job"},
                        409: {"description": "the job has no result (yet)"}})
async def apply(job_id: str, runner: CompensationRunner = Depends(_runner),
                session: RobotProcess = Depends(get_session)) -> CompensationInfo:
    """Apply the job's best setting to the live robot: network, periods, M-neurons."""
    job = _job(runner, job_id)
    if job["result"] is None or job["best"] is None:
        raise HTTPException(409, f"compensation job {job_id!r} is {job['status'].value} and has no best setting yet")
    detail = await run_command(session, apply_command(session, job["best"]))
    runner.record_applied(job_id, detail)
    return _info(_job(runner, job_id))
