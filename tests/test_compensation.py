"""Automatic damage compensation (docs/compensation.md): the search space, the optimizers on
objectives with a known best, and the real objective on the simulator (process pool and Ray)."""

import threading

import numpy as np
import pytest

from server.compensation import compensate
from server.compensation.evaluation import NOT_ARRIVED_COST, TrialObjective, walk_cost
from server.experiments.pool import TrialRunner
from server.compensation.search import Cancelled, simulated_annealing, successive_halving, tpe
from server.compensation.space import PERIODS, SYNC, Candidate, CompensationSpace
from server.experiments import TrialResult, TrialSettings, run_trial


class KnownObjective:
    """A landscape with one known best: squared distance of the genes to a target, blurred
    on short screening walks (a fidelity in seconds) like a short trial's measurement is."""

    def __init__(self, target, noise=0.0):
        self.target = np.asarray(target)
        self.noise = noise
        self.trials = 0
        self.calls = []

    def stream(self, candidates, fidelity=None):
        yield from zip(candidates, self(candidates, fidelity))

    def __call__(self, candidates, fidelity=None):
        self.trials += len(candidates)
        self.calls.append((len(candidates), fidelity))
        costs = []
        for c in candidates:
            true = float(np.sum((np.asarray(c.genes) - self.target) ** 2))
            blur = 0.0 if fidelity is None else self.noise * np.sin(7.0 * sum(c.genes) + fidelity) * 15.0 / fidelity
            costs.append(true + blur)
        return costs


def test_space_sizes_and_candidates():
    three, six = CompensationSpace(3), CompensationSpace(6)
    assert three.size == 180 == len(set(three))  # 5 master periods × (sync or 5 periods)²
    assert six.size == 5 * 6**5
    c = Candidate.from_setting((8, 5, 8), (False, False, True))
    assert c.periods == (8, 5, 8) and c.synchronized == (False, False, True) and c.label() == "8/5/s"
    assert three.uncompensated(8) == Candidate((PERIODS.index(8), SYNC, SYNC))
    rng = np.random.default_rng(0)
    for _ in range(200):
        n = six.neighbour(six.random(rng), rng)
        assert all(0 <= g < k for g, k in zip(n.genes, six.choices))
    with pytest.raises(ValueError, match="cpgs"):
        CompensationSpace(1)


def test_exhaustive_search_finds_the_known_best_of_the_3_cpg_space():
    target = (2, 4, 0)
    objective = KnownObjective(target, noise=0.4)
    result = successive_halving(list(CompensationSpace(3)), objective)
    assert result.best.genes == target
    assert result.best_cost == pytest.approx(0.0)
    # Every candidate screened once on 6 s walks, a quarter on 15 s walks, a sixteenth on full
    # walks, each rung handed to the workers whole.
    assert objective.calls == [(180, 6.0), (45, 15.0), (12, None)]
    assert objective.trials == 180 + 45 + 12
    assert [c.genes for c, _ in result.ranking][0] == target


@pytest.mark.parametrize("method", ["sa", "tpe"])
def test_optimizers_find_the_best_of_the_6_cpg_space(method):
    target = (1, 3, 0, 5, 2, 4)
    space = CompensationSpace(6)
    objective = KnownObjective(target)
    if method == "sa":
        result = simulated_annealing(space, objective, budget=400, seed=3, start=space.uncompensated(4), t0=2.0, t_end=0.05)
    else:
        result = tpe(space, objective, budget=300, seed=3)
    start_cost = objective([space.uncompensated(4)])[0]
    assert result.best_cost <= 1.0 < start_cost  # at most one gene off the optimum of 38 880
    assert result.evaluations <= 410


def test_cancel_returns_the_best_so_far():
    cancel = threading.Event()
    seen = []

    def progress(done, total, best, cost):
        seen.append(done)
        if done >= 20:
            cancel.set()

    space = CompensationSpace(6)
    with pytest.raises(Cancelled) as stop:
        simulated_annealing(space, KnownObjective((0,) * 6), budget=400, seed=1, progress=progress, cancel=cancel)
    assert 20 <= stop.value.result.evaluations < 30
    assert stop.value.result.best is not None and seen == sorted(seen)


def test_walk_cost_ranks_straight_fast_walks_first():
    def walk(dev, heading, speed, arrived=True, distance=2.0):
        return TrialResult(seed=0, outcome="arrived" if arrived else "fell", arrived=arrived,
                           lateral_deviation_m=dev if arrived else None, distance_m=distance,
                           heading_change_deg=heading, mean_speed_m_s=speed, time_s=10.0, final_lateral_m=dev)

    straight, curved = walk(0.02, 2.0, 0.05), walk(0.4, 30.0, 0.05)
    slow = walk(0.02, 2.0, 0.005)
    fallen = walk(0.0, 0.0, 0.0, arrived=False, distance=0.5)
    assert walk_cost(straight, 2.0) < walk_cost(slow, 2.0) < walk_cost(curved, 2.0) < walk_cost(fallen, 2.0)
    assert walk_cost(fallen, 2.0) == pytest.approx(NOT_ARRIVED_COST + 0.75)
    # A short walk is ranked on the 2 m scale: constant curvature, quadratic deviation.
    assert walk_cost(walk(0.01, 1.0, 0.05, distance=0.5), 0.5) == pytest.approx(walk_cost(walk(0.16, 4.0, 0.05), 2.0))
    # A screening walk cut off by its time limit is measured where it stopped ...
    cut = TrialResult(seed=0, outcome="timeout", arrived=False, lateral_deviation_m=None, distance_m=0.5,
                      heading_change_deg=1.0, mean_speed_m_s=0.05, time_s=10.0, final_lateral_m=0.01)
    assert walk_cost(cut, 2.0, screening=True) == pytest.approx(walk_cost(walk(0.16, 4.0, 0.05), 2.0))
    # ... while a full walk that ran out of time did not arrive.
    assert walk_cost(cut, 2.0) == pytest.approx(NOT_ARRIVED_COST + 0.75)


SHORT = dict(distance_m=0.25, settle_s=0.5, warmup_updates=400)


def test_real_objective_matches_independent_trials_and_picks_their_best():
    """Successive halving on the simulator over three settings for RH + LM locked."""
    base = TrialSettings(damage=(("LM", "ctr_locked"), ("RH", "ctr_locked")), **SHORT)
    candidates = [Candidate.from_setting(p, (False, True, True)) for p in ((4, 4, 4), (5, 5, 5), (8, 8, 8))]
    with TrialRunner(workers=2) as runner:
        objective = TrialObjective(base, runner, seeds=(11,))
        result = successive_halving(candidates, objective, rungs=(None,))
    direct = {c: walk_cost(run_trial(objective.settings(c), 11), 0.25) for c in candidates}
    assert {c: objective.cost(c) for c in candidates} == direct
    assert result.best == min(direct, key=direct.get)
    assert objective.trials == 3


def test_ray_local_gives_the_same_costs_as_the_process_pool():
    base = TrialSettings(damage=(("RF", "ctr_locked"),), **SHORT)
    candidates = [Candidate.from_setting((4, 5, 4), (False, False, True)), Candidate.from_setting((4, 4, 6), (False, True, False))]
    costs = {}
    for name, runner in (("pool", TrialRunner(workers=2)), ("ray", TrialRunner(workers=2, ray_address="local"))):
        with runner:
            costs[name] = TrialObjective(base, runner, seeds=(5,))(candidates, 3.0)
    assert costs["ray"] == costs["pool"]


def test_compensate_reports_before_and_after_walks():
    result = compensate(
        {"RH": "ctr_locked", "LM": "ctr_locked"}, n_cpgs=3, method="sa", budget=5, seed=2,
        base=TrialSettings(**SHORT), workers=2,
    )
    data = result.to_dict()
    assert data["before"]["setting"]["label"] == "4/s/s"
    assert data["after"]["setting"] == data["best"]
    assert data["trials"] >= 5 and data["wall_time_s"] > 0
    assert len(data["after"]["path"]) > 2


def test_compensate_never_recommends_worse_than_no_change(monkeypatch):
    """When every setting the search measured on full walks is worse than the damaged robot's
    own gait (short screening walks can mislead), the recommendation is to change nothing."""
    import server.compensation as comp

    def search_that_finds_only_bad_settings(space, objective, budget, seed, **kw):
        bad = Candidate.from_setting((4, 9, 9, 9, 9, 9), (False,) * 6)
        return comp.SearchResult("tpe", bad, objective([bad])[0] + 100.0, objective.trials, [(bad, 100.0)])

    monkeypatch.setattr(comp, "tpe", search_that_finds_only_bad_settings)
    result = compensate({"RF": "ctr_locked"}, n_cpgs=6, method="tpe", seed=1, base=TrialSettings(**SHORT), workers=1)
    assert result.best == CompensationSpace(6).uncompensated(4)
    assert result.to_dict()["after"]["setting"]["label"] == "4/s/s/s/s/s"
    assert [c for c, _ in result.search.ranking][0] == result.best
