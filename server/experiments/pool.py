"""Runs batches of seeded trials: in this process, on a local process pool, or as Ray tasks.

The experiments, the convergence benchmark, the robustness sweep and the compensation
search all run their trials through :class:`TrialRunner`, so each works on a Ray cluster
(``ray_address``) the same way it works locally.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
from typing import Iterator, Sequence

from server.experiments.trial import TrialResult, TrialSettings, run_trial


class TrialRunner:
    """Runs batches of (settings, seed) trials: a local process pool, or Ray tasks.

    ``ray_address``: None = the process pool; "auto" or "host:port" = an existing Ray
    cluster; "local" = a Ray instance started in this process (for tests and laptops).
    """

    def __init__(self, workers: int = 2, ray_address: str | None = None):
        self.workers = max(1, int(workers))
        self.ray_address = ray_address
        self._pool: cf.ProcessPoolExecutor | None = None
        self._ray_task = None

    def __enter__(self) -> "TrialRunner":
        if self.ray_address is not None:
            import ray

            if not ray.is_initialized():
                if self.ray_address == "local":
                    ray.init(num_cpus=self.workers, include_dashboard=False, log_to_driver=False)
                else:
                    ray.init(address=self.ray_address, log_to_driver=False)
            self._ray_task = ray.remote(run_trial)
        elif self.workers > 1:
            # spawn: a fresh interpreter per worker, safe from a threaded server process.
            self._pool = cf.ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"))
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None
        if self._ray_task is not None and self.ray_address == "local":
            import ray

            ray.shutdown()
        self._ray_task = None

    def run(self, jobs: Sequence[tuple[TrialSettings, int]]) -> list[TrialResult]:
        return list(self.imap(jobs))

    def imap(self, jobs: Sequence[tuple[TrialSettings, int]]) -> Iterator[TrialResult]:
        """The results in the order of ``jobs``, each as soon as it and those before it are done."""
        if not jobs:
            return
        if self._ray_task is not None:
            import ray

            for ref in [self._ray_task.remote(s, seed) for s, seed in jobs]:
                yield ray.get(ref)
        elif self._pool is not None:
            yield from self._pool.map(run_trial, *zip(*jobs))
        else:
            for s, seed in jobs:
                yield run_trial(s, seed)
