"""The simulated walk is converged: halving the physics step and doubling the solver
iterations gives the same damaged walk (docs/simulation.md, "Convergence"; the full table
is benchmarks/bench_convergence.py). Reduced here: one seed, short walks, the two damage
conditions that react most to the numerics."""

from __future__ import annotations

import pytest

from server.backends.simulation import ENGINES, default_numerics
from server.experiments.runner import conditions_for
from server.experiments.trial import run_trial

#: (experiment, condition, distance, m): Fig. 13's tripod on two locked legs turns within
#: half a metre; Fig. 10's period-8 damage walks slowly, so a shorter stretch.
CASES = (("fig13", "S1", 0.5), ("fig10", "middle P8", 0.25))
#: Measured here: at most 0.16 cm and 1.0° apart (either engine). With PyBullet's friction
#: anchors, which were step dependent, Fig. 13 S1 moved 6 cm and 7° over 1 m.
DEVIATION_TOLERANCE_M, HEADING_TOLERANCE_DEG = 0.01, 2.0


@pytest.mark.slow
@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("experiment,label,distance_m", CASES)
def test_halving_the_step_gives_the_same_damaged_walk(engine, experiment, label, distance_m):
    base = default_numerics(engine)
    refined = {"physics_dt_s": base["physics_dt_s"] / 2, "solver_iterations": base["solver_iterations"] * 2}
    results = [
        run_trial(conditions_for(experiment, overrides={"engine": engine, "sim": numerics, "distance_m": distance_m})[label], 0)
        for numerics in (base, refined)
    ]
    a, b = results
    assert a.arrived and b.arrived
    assert abs(a.lateral_deviation_m - b.lateral_deviation_m) <= DEVIATION_TOLERANCE_M, (a, b)
    assert abs(a.heading_change_deg - b.heading_change_deg) <= HEADING_TOLERANCE_DEG, (a, b)
