"""Automatic leg-damage compensation (docs/compensation.md): find CPG periods and M-neuron
settings that walk the damaged robot straight again, measured in headless simulated trials.

The paper tunes the periods by hand and names automatic tuning as future work; its
follow-up (Ren et al., Information Sciences 2015) learned them by simulated annealing.
Here: for 3 CPGs the whole space (180 settings) by successive halving (6 s walks, the best
quarter 15 s walks, the best sixteenth full 2 m walks); for 6 CPGs (38 880 settings) optuna's TPE
on 10 s walks, with simulated annealing on full walks as the baseline.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field, replace
from typing import Callable

from server.experiments import TrialSettings

from server.experiments.pool import TrialRunner

from .evaluation import CostWeights, TrialObjective, walk_cost
from .search import Cancelled, SearchResult, simulated_annealing, successive_halving, tpe
from .space import Candidate, CompensationSpace

METHODS = ("auto", "exhaustive", "sa", "tpe")
#: Trials a 6-CPG search may spend by default (SA on full walks, TPE on 10 s screening walks).
DEFAULT_BUDGET = {"sa": 60, "tpe": 80}


@dataclass
class CompensationResult:
    damage: dict[str, str]
    n_cpgs: int
    method: str
    search: SearchResult
    wall_time_s: float
    before: dict
    """The uncompensated walk (every CPG at the base period, synchronized): trial result."""
    after: dict
    """The best setting's walk, same seed."""
    cancelled: bool = False
    weights: CostWeights = field(default_factory=CostWeights)

    @property
    def best(self) -> Candidate:
        return self.search.best

    def to_dict(self) -> dict:
        return {
            "damage": self.damage,
            "n_cpgs": self.n_cpgs,
            "method": self.method,
            "best": self.best.to_dict() if self.best else None,
            "best_cost": self.search.best_cost,
            "trials": self.search.evaluations,
            "wall_time_s": self.wall_time_s,
            "cancelled": self.cancelled,
            "ranking": self.search.to_dict()["ranking"],
            "before": self.before,
            "after": self.after,
        }


def compensate(
    damage: dict[str, str],
    n_cpgs: int = 3,
    method: str = "auto",
    base_period: int = 4,
    budget: int | None = None,
    seed: int = 0,
    workers: int = 2,
    ray_address: str | None = None,
    base: TrialSettings | None = None,
    progress: Callable[[int, int, Candidate | None, float], None] | None = None,
    cancel: threading.Event | None = None,
) -> CompensationResult:
    """Search CPG settings for this damage (see module doc); deterministic per seed.

    ``base`` holds everything but the periods (damage is taken from ``damage``); the
    trials use perturbation seed ``seed``. A cancelled search returns the best so far.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    space = CompensationSpace(n_cpgs)
    if method == "auto":
        method = "exhaustive" if n_cpgs == 3 else "tpe"
    base = replace(
        base or TrialSettings(),
        n_cpgs=n_cpgs, periods=(base_period,) * n_cpgs, synchronized=(True,) * (n_cpgs - 1),
        damage=tuple(sorted(damage.items())),
    )
    started = time.perf_counter()
    cancelled = False
    with TrialRunner(workers, ray_address) as runner:
        objective = TrialObjective(base, runner, seeds=(seed,))
        kw = dict(progress=progress or (lambda *_: None), cancel=cancel)
        batch = max(2, runner.workers)
        try:
            if method == "exhaustive":
                result = successive_halving(list(space), objective, method="exhaustive", **kw)
            elif method == "sa":
                result = simulated_annealing(
                    space, objective, budget or DEFAULT_BUDGET["sa"], seed,
                    start=space.uncompensated(base_period), batch=batch, **kw,
                )
            else:
                result = tpe(space, objective, budget or DEFAULT_BUDGET["tpe"], seed, batch=batch, **kw)
        except Cancelled as stop:
            result, cancelled = stop.result, True
        before_candidate = space.uncompensated(base_period)
        before_cost = objective([before_candidate])[0]
        if before_cost < result.best_cost:
            # Short screening walks can mislead: never recommend worse than no change.
            result.best, result.best_cost = before_candidate, before_cost
            result.ranking = sorted({**dict(result.ranking), before_candidate: before_cost}.items(), key=lambda kv: (kv[1], kv[0]))[:10]
        before = objective.results[(before_candidate, None)][0]
        after = objective.results[(result.best, None)][0] if result.best else None
    return CompensationResult(
        damage=dict(damage), n_cpgs=n_cpgs, method=method, search=result,
        wall_time_s=time.perf_counter() - started,
        before={"setting": before_candidate.to_dict(), **before.to_dict()},
        after={"setting": result.best.to_dict(), **after.to_dict()} if after else {},
        cancelled=cancelled, weights=objective.weights,
    )


__all__ = [
    "METHODS",
    "Candidate",
    "CompensationResult",
    "CompensationSpace",
    "CostWeights",
    "compensate",
    "walk_cost",
]
