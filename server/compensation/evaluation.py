"""The compensation objective: candidates measured in headless simulated trials of the
damaged robot, on a local process pool or as Ray tasks.

A candidate is measured at a fidelity: ``None`` is the full walk (the trial settings'
distance, 2 m by default: the paper's measure), a number is a short screening walk of that
many seconds. The cost of a walk that covered D metres is, in metres at 2 m:

    (2/D)²·|lateral deviation| + heading_weight_m·(2/D)·|heading change|
        + speed_weight_m·max(0, 1 − speed / good_speed)

(a path of constant curvature deviates ∝ D² and turns ∝ D, so short walks rank on the same
scale as full ones). A walk that falls over or stalls, or a full walk that runs out of time,
costs NOT_ARRIVED_COST plus the share of the distance it did not cover.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Iterator, Sequence

from server.experiments import TrialResult, TrialSettings
from server.experiments.pool import TrialRunner

from .space import Candidate

FULL_DISTANCE_M = 2.0
NOT_ARRIVED_COST = 10.0


@dataclass(frozen=True)
class CostWeights:
    heading_weight_m: float = 0.2
    """Cost of one radian of heading change, m."""
    speed_weight_m: float = 0.3
    """Cost of standing still, m; nothing at or above ``good_speed_m_s``."""
    good_speed_m_s: float = 0.03
    slowest_speed_m_s: float = 0.01
    """Trials get distance / slowest speed of simulated time to arrive."""


def walk_cost(result: TrialResult, target_distance_m: float, weights: CostWeights = CostWeights(), screening: bool = False) -> float:
    """Cost of one measured walk (see module doc); lower is better.

    ``screening``: a walk cut off by its time limit is measured where it stopped.
    """
    if result.arrived and result.lateral_deviation_m is not None:
        distance, lateral = target_distance_m, result.lateral_deviation_m
    elif screening and result.outcome == "timeout" and result.distance_m > 0.02:
        distance, lateral = result.distance_m, result.final_lateral_m
    else:
        return NOT_ARRIVED_COST + max(0.0, 1.0 - result.distance_m / target_distance_m)
    scale = FULL_DISTANCE_M / distance
    return (
        scale**2 * abs(lateral)
        + weights.heading_weight_m * scale * abs(math.radians(result.heading_change_deg))
        + weights.speed_weight_m * max(0.0, 1.0 - result.mean_speed_m_s / weights.good_speed_m_s)
    )


Fidelity = float | None
"""None: the full walk; seconds: a screening walk that long."""


class TrialObjective:
    """Cost of candidates for one damage case; every (candidate, fidelity) is run once.

    ``base`` carries the damage, grouping, full distance and everything but the periods;
    each candidate's cost is the mean over ``seeds`` (perturbed trials, see
    server.backends.simulation.PerturbationSpec).
    """

    def __init__(self, base: TrialSettings, runner: TrialRunner, seeds: Sequence[int] = (0,), weights: CostWeights = CostWeights()):
        self.base = base
        self.runner = runner
        self.seeds = tuple(seeds)
        self.weights = weights
        self.results: dict[tuple[Candidate, float], list[TrialResult]] = {}
        self.trials = 0

    def settings(self, candidate: Candidate, fidelity: Fidelity = None) -> TrialSettings:
        if candidate.n_cpgs != self.base.n_cpgs:
            raise ValueError(f"candidate for {candidate.n_cpgs} CPGs, trials have {self.base.n_cpgs}")
        max_time_s = self.base.distance_m / self.weights.slowest_speed_m_s if fidelity is None else fidelity
        return replace(self.base, periods=candidate.periods, synchronized=candidate.synchronized[1:], max_time_s=max_time_s)

    def __call__(self, candidates: Sequence[Candidate], fidelity: Fidelity = None) -> list[float]:
        costs = dict(self.stream(candidates, fidelity))
        return [costs[c] for c in candidates]

    def stream(self, candidates: Sequence[Candidate], fidelity: Fidelity = None) -> Iterator[tuple[Candidate, float]]:
        """(candidate, cost) in the order of ``candidates`` (each once), as each one's trials
        are done; all of them are handed to the runner at once."""
        unique = list(dict.fromkeys(candidates))
        todo = [c for c in unique if (c, fidelity) not in self.results]
        jobs = [(self.settings(c, fidelity), seed) for c in todo for seed in self.seeds]
        results = self.runner.imap(jobs)
        for c in unique:
            if (c, fidelity) not in self.results:
                self.results[(c, fidelity)] = [next(results) for _ in self.seeds]
                self.trials += len(self.seeds)
            yield c, self.cost(c, fidelity)

    def cost(self, candidate: Candidate, fidelity: Fidelity = None) -> float:
        runs = self.results[(candidate, fidelity)]
        screening = fidelity is not None
        return sum(walk_cost(r, self.base.distance_m, self.weights, screening) for r in runs) / len(runs)
