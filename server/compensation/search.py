"""Searches over a :class:`CompensationSpace`.

Every search asks an :class:`Objective` for the costs of candidates at a fidelity (None =
the full walk, or a screening walk of so many seconds): in batches that run in parallel, or
(successive halving, whose rungs do not depend on their own results) a whole rung streamed
through the workers, so no worker waits for a batch's slowest walk. A search stops early
when its ``cancel`` event is set. Lower cost is better.

- :func:`successive_halving`: every candidate on short walks, the best quarter on longer ones,
  the best on full walks. Over the whole space it is the exhaustive search for 3 CPGs.
- :func:`simulated_annealing`: the follow-up paper's optimizer (Ren et al. 2015), the baseline,
  on full walks.
- :func:`tpe`: optuna's tree-structured Parzen estimator on short walks, then the best few
  candidates re-measured on full walks.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field
from typing import Callable, Iterator, Protocol, Sequence

import numpy as np

from .space import Candidate, CompensationSpace


Fidelity = float | None
"""None: the full walk; seconds: a screening walk that long."""


class Objective(Protocol):
    def __call__(self, candidates: Sequence[Candidate], fidelity: Fidelity = None) -> list[float]: ...

    def stream(self, candidates: Sequence[Candidate], fidelity: Fidelity = None) -> Iterator[tuple[Candidate, float]]:
        """(candidate, cost) for each of ``candidates`` in order, each as soon as it is known."""

    trials: int
    """Simulated trials run so far (cached repeats not counted)."""


class Cancelled(Exception):
    """The search was cancelled; ``result`` holds the best found until then."""

    def __init__(self, result: "SearchResult"):
        super().__init__("cancelled")
        self.result = result


@dataclass
class SearchResult:
    method: str
    best: Candidate
    best_cost: float
    evaluations: int
    ranking: list[tuple[Candidate, float]] = field(default_factory=list)
    """Best candidates measured at full length, best first."""

    def to_dict(self) -> dict:
        return {
            "method": self.method,
            "best": self.best.to_dict() if self.best else None,
            "best_cost": self.best_cost,
            "evaluations": self.evaluations,
            "ranking": [{**c.to_dict(), "cost": cost} for c, cost in self.ranking],
        }


Progress = Callable[[int, int, Candidate | None, float], None]
"""progress(done, total, best_so_far, best_cost) in trials."""


def _noop(*_):
    pass


def _batches(items: Sequence, size: int):
    for i in range(0, len(items), size):
        yield items[i : i + size]


class _Tracker:
    """Best-so-far at full length, the progress callback and the cancel check."""

    def __init__(self, method: str, objective: Objective, total: int, progress: Progress, cancel: threading.Event | None):
        self.method, self.objective, self.total = method, objective, total
        self.progress, self.cancel = progress, cancel
        self.full: dict[Candidate, float] = {}

    def record(self, candidates, costs, full: bool) -> None:
        if full:
            self.full.update(zip(candidates, costs))
        best = self.best()
        self.progress(self.objective.trials, self.total, best[0] if best else None, best[1] if best else math.inf)
        if self.cancel is not None and self.cancel.is_set():
            raise Cancelled(self.result())

    def best(self):
        return min(self.full.items(), key=lambda kv: (kv[1], kv[0])) if self.full else None

    def result(self) -> SearchResult:
        ranking = sorted(self.full.items(), key=lambda kv: (kv[1], kv[0]))
        best = ranking[0] if ranking else (None, math.inf)
        return SearchResult(self.method, best[0], best[1], self.objective.trials, ranking[:10])


def successive_halving(
    candidates: Sequence[Candidate],
    objective: Objective,
    rungs: Sequence[Fidelity] = (6.0, 15.0, None),
    eta: int = 4,
    progress: Progress = _noop,
    cancel: threading.Event | None = None,
    method: str = "successive_halving",
) -> SearchResult:
    """Measure every candidate at ``rungs[0]``, keep the best 1/eta for the next rung, ...

    The last rung should be the full walk (None). With a single rung this is a plain
    exhaustive search.
    """
    pool = sorted(set(candidates))
    sizes = [len(pool)]
    for _ in rungs[1:]:
        sizes.append(max(1, math.ceil(sizes[-1] / eta)))
    tracker = _Tracker(method, objective, sum(sizes), progress, cancel)
    for rung, (fidelity, size) in enumerate(zip(rungs, sizes)):
        pool = pool[:size]
        costs: dict[Candidate, float] = {}
        for candidate, cost in objective.stream(pool, fidelity):
            costs[candidate] = cost
            tracker.record([candidate], [cost], full=rung == len(rungs) - 1)
        pool = sorted(pool, key=lambda c: (costs[c], c))
    return tracker.result()


def simulated_annealing(
    space: CompensationSpace,
    objective: Objective,
    budget: int,
    seed: int,
    start: Candidate | None = None,
    t0: float = 0.3,
    t_end: float = 0.01,
    batch: int = 2,
    progress: Progress = _noop,
    cancel: threading.Event | None = None,
) -> SearchResult:
    """Metropolis acceptance with a geometric cooling from ``t0`` to ``t_end`` (cost units).

    Each step proposes ``batch`` neighbours of the current candidate, measured in parallel,
    and considers the best of them for acceptance.
    """
    rng = np.random.default_rng(seed)
    tracker = _Tracker("simulated_annealing", objective, budget, progress, cancel)
    current = start if start is not None else space.random(rng)
    cost = objective([current])[0]
    tracker.record([current], [cost], full=True)
    steps = max(1, (budget - 1) // batch)
    for k in range(steps):
        temperature = t0 * (t_end / t0) ** (k / max(1, steps - 1))
        proposals = [space.neighbour(current, rng) for _ in range(batch)]
        costs = objective(proposals)
        tracker.record(proposals, costs, full=True)
        j = int(np.argmin(costs))
        if costs[j] <= cost or rng.random() < math.exp(-(costs[j] - cost) / temperature):
            current, cost = proposals[j], costs[j]
    return tracker.result()


def tpe(
    space: CompensationSpace,
    objective: Objective,
    budget: int,
    seed: int,
    screen_s: float = 10.0,
    finalists: int = 6,
    batch: int = 2,
    progress: Progress = _noop,
    cancel: threading.Event | None = None,
) -> SearchResult:
    """Optuna's TPE sampler on ``screen_s`` walks, the best ``finalists`` on full walks."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=seed, n_startup_trials=min(20, budget // 4), multivariate=True)
    study = optuna.create_study(sampler=sampler)
    tracker = _Tracker("tpe", objective, budget + finalists, progress, cancel)
    screened: dict[Candidate, float] = {}
    for _ in range(max(1, budget // batch)):
        trials = [study.ask() for _ in range(batch)]
        proposals = [
            Candidate(tuple(t.suggest_int(f"g{i}", 0, c - 1) for i, c in enumerate(space.choices))) for t in trials
        ]
        costs = objective(proposals, screen_s)
        for trial, candidate, value in zip(trials, proposals, costs):
            study.tell(trial, value)
            screened[candidate] = value
        tracker.record(proposals, costs, full=False)
    best = sorted(screened, key=lambda c: (screened[c], c))[:finalists]
    for chunk in _batches(best, batch):
        tracker.record(chunk, objective(chunk), full=True)
    return tracker.result()
