"""``/api/experiments``: the paper's experiments as background jobs (docs/api.md).

A job runs ``server.experiments.run_experiment`` in its own process (``server.jobs``; it
fans out to worker processes itself), so it never shares the live loop's interpreter; its
status, progress and results are committed to SQLite as they arrive.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

from fastapi import APIRouter, Depends, HTTPException, Query, Request, Response
from fastapi.responses import FileResponse

from server.api.deps import MUTATION_RESPONSES, require_token
from server.jobs import JobProcess, JobQueue
from server.schemas import ExperimentCreate, ExperimentCreated, ExperimentInfo, JobStatus
from server.storage import Storage

router = APIRouter(prefix="/api/experiments", tags=["experiments"])


#: Jobs waiting or running at most; more is refused (409) rather than queued for hours.
MAX_PENDING = 8
#: How long a cancel waits for the running job's processes to stop (server.jobs: SIGTERM,
#: then SIGKILL after 5 s) before it answers with the status as it is.
CANCEL_WAIT_S = 10.0


def experiment_arguments(name: str, settings: dict[str, Any]) -> dict[str, Any]:
    """``custom`` takes its trial settings; the paper's experiments take overrides that
    apply to every condition (e.g. ``distance_m``)."""
    if name == "custom":
        return {"settings": settings}
    return {"overrides": settings or None}


def validate_settings(name: str, settings: dict[str, Any]) -> None:
    """Refuse bad settings now (422) instead of in the job; raises ValueError naming the field."""
    from server.experiments import conditions_for

    try:
        conditions_for(name, **experiment_arguments(name, settings))
    except TypeError as e:  # an override that is no trial setting
        raise ValueError(f"settings: {e}") from None


def _experiment_work(name: str, trials: int, seed: int, settings: dict, out_dir: str, workers: int | None,
                     report) -> dict:
    """The work of a job process (see server.jobs)."""
    from server.experiments import run_experiment

    result = run_experiment(name, trials=trials, seed=seed, out_dir=Path(out_dir), workers=workers,
                            progress=lambda done, total: report(done / max(total, 1)),
                            **experiment_arguments(name, settings))
    return result.to_dict()


class ExperimentRunner:
    """Runs queued jobs one at a time, each in its own process (server.jobs)."""

    def __init__(self, storage: Storage, workers: int | None):
        self.storage = storage
        self.workers = workers
        # Guards a job's move out of "queued" (started or cancelled) and the cancel requests.
        self._lock = threading.Lock()
        self._submit_lock = threading.Lock()
        self._cancel_requested: set[str] = set()
        self._finished: dict[str, threading.Event] = {}
        self._queue = JobQueue("experiments", self._run_job, self._job_failed)

    def out_dir(self, job_id: str) -> Path:
        return self.storage.data_dir / "experiments" / job_id

    def submit(self, body: ExperimentCreate) -> str | None:
        """Queue a job; None when :data:`MAX_PENDING` are already queued or running (the
        count and the insert under one lock, so concurrent requests cannot pass it)."""
        with self._submit_lock:
            if self.storage.pending_experiments() >= MAX_PENDING:
                return None
            job_id = self.storage.create_experiment(body.name.value, body.trials, body.seed, body.all_settings())
        self._queue.put(job_id)
        return job_id

    def cancel(self, job_id: str) -> bool:
        """Cancel a queued job at once, or stop a running one and its workers (waiting up to
        CANCEL_WAIT_S for them). False when the job had already ended."""
        with self._lock:
            status = self.storage.experiment(job_id)["status"]
            if status == JobStatus.QUEUED.value:
                self.storage.update_experiment(job_id, status=JobStatus.CANCELLED, finished=time.time())
                return True
            if status != JobStatus.RUNNING.value:
                return False
            self._cancel_requested.add(job_id)
            finished = self._finished.get(job_id)
        if finished is not None:
            finished.wait(CANCEL_WAIT_S)
        return True

    def close(self) -> None:
        """Stop the running job (and its workers) and the runner; queued jobs stay queued
        in the database and are reported interrupted at the next start."""
        self._queue.close()

    def _job_failed(self, job_id: str, error: Exception) -> None:
        self.storage.update_experiment(job_id, status=JobStatus.FAILED, error=str(error), finished=time.time())

    def _run_job(self, job_id: str) -> None:
        with self._lock:
            job = self.storage.experiment(job_id)
            if job["status"] != JobStatus.QUEUED.value:  # cancelled while it waited
                return
            self.storage.update_experiment(job_id, status=JobStatus.RUNNING)
            finished = self._finished[job_id] = threading.Event()
        try:
            self._run_started_job(job)
        finally:
            with self._lock:
                self._cancel_requested.discard(job_id)
                del self._finished[job_id]
            finished.set()

    def _run_started_job(self, job: dict[str, Any]) -> None:
        job_id = job["id"]
        out_dir = self.out_dir(job_id)
        out_dir.mkdir(parents=True, exist_ok=True)
        process = JobProcess(
            _experiment_work, (job["name"], job["trials"], job["seed"], job["settings"], str(out_dir), self.workers),
            name=f"experiment-{job_id}",
        )
        stopping = self._queue.stopping
        outcome = process.run(lambda value: self.storage.update_experiment(job_id, progress=min(1.0, float(value))),
                              lambda: stopping.is_set() or job_id in self._cancel_requested)
        if outcome is None and job_id in self._cancel_requested:
            self.storage.update_experiment(job_id, status=JobStatus.CANCELLED, finished=time.time())
        elif outcome is None:
            status = JobStatus.INTERRUPTED if stopping.is_set() else JobStatus.FAILED
            self.storage.update_experiment(job_id, status=status, finished=time.time(),
                                           error=f"the job process ended with exit code {process.exitcode}")
        elif outcome[0] == "failed":
            self.storage.update_experiment(job_id, status=JobStatus.FAILED, error=outcome[1], finished=time.time())
        else:
            result = dict(outcome[1])
            figures = [Path(p).name for p in result.pop("figures", [])]
            if result.get("csv"):
                result["csv"] = Path(result["csv"]).name
            self.storage.update_experiment(job_id, status=JobStatus.DONE, progress=1.0, result=result,
                                           figures=figures, finished=time.time())


def _info(job: dict[str, Any]) -> ExperimentInfo:
    urls = [f"/api/experiments/{job['id']}/figures/{name}" for name in job["figures"]]
    has_csv = (job["result"] or {}).get("csv") or job.get("csv")  # the latter: listed without results
    csv = f"/api/experiments/{job['id']}/trials.csv" if has_csv else None
    return ExperimentInfo(**{**job, "figures": urls, "trials_csv": csv})


def _runner(request: Request) -> ExperimentRunner:
    return request.app.state.experiments


@router.post("", status_code=202, response_model=ExperimentCreated, dependencies=[Depends(require_token)],
             responses={**MUTATION_RESPONSES, 409: {"description": "too many jobs pending"}})
def create(body: ExperimentCreate, runner: ExperimentRunner = Depends(_runner)) -> ExperimentCreated:
    """Queue a headless experiment (fig10, fig12, fig13, gaits or custom); returns its id at once."""
    try:
        validate_settings(body.name.value, body.all_settings())
    except ValueError as e:
        raise HTTPException(422, [{"loc": ["body", "settings"], "msg": str(e), "type": "value_error"}]) from None
    job_id = runner.submit(body)
    if job_id is None:
        raise HTTPException(409, f"{MAX_PENDING} experiments are already queued or running; wait for one to finish")
    return ExperimentCreated(id=job_id, url=f"/api/experiments/{job_id}")


@router.get("", response_model=list[ExperimentInfo])
def list_all(response: Response, limit: int = Query(100, ge=1, le=1000), offset: int = Query(0, ge=0, le=2**62),
             results: bool = Query(True, description="false: without each job's result (GET /{id} has it)"),
             runner: ExperimentRunner = Depends(_runner)) -> list[ExperimentInfo]:
    """A page of the experiments, newest first; ``X-Total-Count`` says how many there are."""
    jobs, total = runner.storage.experiments(limit, offset, results)
    response.headers["X-Total-Count"] = str(total)
    return [_info(job) for job in jobs]


def _job(runner: ExperimentRunner, job_id: str) -> dict[str, Any]:
    job = runner.storage.experiment(job_id)
    if job is None:
        raise HTTPException(404, f"no experiment {job_id!r}")
    return job


@router.get("/{job_id}", response_model=ExperimentInfo, responses={404: {"description": "no such experiment"}})
def get_one(job_id: str, runner: ExperimentRunner = Depends(_runner)) -> ExperimentInfo:
    return _info(_job(runner, job_id))


@router.delete("/{job_id}", response_model=ExperimentInfo, dependencies=[Depends(require_token)],
               responses={**MUTATION_RESPONSES, 404: {"description": "no such experiment"},
                          409: {"description": "the job has already ended"}})
def cancel(job_id: str, runner: ExperimentRunner = Depends(_runner)) -> ExperimentInfo:
    """Cancel a job: a queued one never runs, a running one's processes (job and workers)
    are stopped; answers with its status then (``cancelled``). An ended job → 409."""
    _job(runner, job_id)
    if not runner.cancel(job_id):
        raise HTTPException(409, f"experiment {job_id!r} has already ended ({_job(runner, job_id)['status']})")
    return _info(_job(runner, job_id))


@router.get("/{job_id}/trials.csv", response_class=FileResponse, responses={404: {"description": "no CSV (yet)"}})
def trials_csv(job_id: str, runner: ExperimentRunner = Depends(_runner)) -> FileResponse:
    """Every trial of a finished job as CSV."""
    result = _job(runner, job_id)["result"] or {}
    if not result.get("csv"):
        raise HTTPException(404, f"experiment {job_id!r} has no trials CSV (yet)")
    return _file(runner.out_dir(job_id) / result["csv"], "text/csv")


@router.get("/{job_id}/figures/{name}", response_class=FileResponse, responses={404: {"description": "no such figure"}})
def figure(job_id: str, name: str, runner: ExperimentRunner = Depends(_runner)) -> FileResponse:
    # Only names the job reported are served: no path from the request reaches the disk.
    if name not in _job(runner, job_id)["figures"]:
        raise HTTPException(404, f"experiment {job_id!r} has no figure {name!r}")
    return _file(runner.out_dir(job_id) / name, "image/png")


def _file(path: Path, media_type: str) -> FileResponse:
    if not path.is_file():  # reported once, removed from the data directory since
        raise HTTPException(404, f"{path.name} is no longer in the data directory")
    return FileResponse(path, media_type=media_type)
