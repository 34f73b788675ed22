"""Is the simulated walk converged? The headline conditions at the engine's default numerics
and with the physics step halved and the solver iterating twice as much.

For healthy P4 and P8, Fig. 10 with the middle CPG at 4, 5, 6 and all at 8, and Fig. 13 S1
and S2 (server.experiments.runner), ``--trials`` seeded trials each: the mean lateral
deviation at 2 m and the mean heading change, per numerics setting, and their difference.
Converged means every difference is within 3 cm and 3° (docs/simulation.md, "Convergence").

    python benchmarks/bench_convergence.py [--engine pybullet] [--trials 5] [--workers 2]
"""

from __future__ import annotations

import argparse
import time

from server.backends.simulation import ENGINES, default_numerics
from server.experiments.runner import conditions_for, run_trials, summarize

HEADLINE = (("gaits", "P4"), ("gaits", "P8"), ("fig10", "middle P4"), ("fig10", "middle P5"), ("fig10", "middle P6"),
            ("fig10", "middle P8"), ("fig13", "S1"), ("fig13", "S2"))
TOLERANCE_M, TOLERANCE_DEG = 0.03, 3.0


def refined(numerics: dict) -> dict:
    return {"physics_dt_s": numerics["physics_dt_s"] / 2, "solver_iterations": numerics["solver_iterations"] * 2}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--engine", choices=ENGINES, default=ENGINES[0])
    parser.add_argument("--trials", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--physics-dt", type=float, default=None, help="base step instead of the engine's default")
    parser.add_argument("--solver-iterations", type=int, default=None, help="base iterations instead of the default")
    args = parser.parse_args()

    base = default_numerics(args.engine)
    if args.physics_dt:
        base["physics_dt_s"] = args.physics_dt
    if args.solver_iterations:
        base["solver_iterations"] = args.solver_iterations
    settings = {"base": base, "refined": refined(base)}
    conditions = {}
    for tag, numerics in settings.items():
        for experiment, label in HEADLINE:
            s = conditions_for(experiment, overrides={"engine": args.engine, "sim": numerics})[label]
            conditions[(tag, f"{experiment} {label}")] = s
    t0 = time.perf_counter()
    summary = summarize(run_trials(conditions, args.trials, args.seed, args.workers))
    wall = time.perf_counter() - t0

    b, r = settings["base"], settings["refined"]
    print(f"engine {args.engine}; {args.trials} trials from seed {args.seed}; base {b['physics_dt_s'] * 1e3:g} ms x "
          f"{b['solver_iterations']}, refined {r['physics_dt_s'] * 1e3:g} ms x {r['solver_iterations']}; {wall:.0f} s")
    print("| condition | base: deviation (cm) / heading (°) | refined | Δ deviation (cm) | Δ heading (°) | converged |")
    print("|---|---|---|---|---|---|")
    worst = 0.0
    for experiment, label in HEADLINE:
        name = f"{experiment} {label}"
        a, c = summary[("base", name)], summary[("refined", name)]
        if a["deviation_mean_m"] is None or c["deviation_mean_m"] is None:
            print(f"| {name} | {a['arrived']}/{a['trials']} arrived | {c['arrived']}/{c['trials']} arrived | – | – | no |")
            worst = float("inf")
            continue
        dd = 100 * (c["deviation_mean_m"] - a["deviation_mean_m"])
        dh = c["heading_change_mean_deg"] - a["heading_change_mean_deg"]
        ok = abs(dd) <= 100 * TOLERANCE_M and abs(dh) <= TOLERANCE_DEG and a["arrived"] == c["arrived"]
        worst = max(worst, abs(dd) / (100 * TOLERANCE_M), abs(dh) / TOLERANCE_DEG)
        print(f"| {name} | {100 * a['deviation_mean_m']:+.1f} ± {100 * (a['deviation_std_m'] or 0):.1f} / "
              f"{a['heading_change_mean_deg']:+.1f} | {100 * c['deviation_mean_m']:+.1f} ± {100 * (c['deviation_std_m'] or 0):.1f}"
              f" / {c['heading_change_mean_deg']:+.1f} | {dd:+.1f} | {dh:+.1f} | {'yes' if ok else 'NO'} |")
    print(f"worst difference / tolerance: {worst:.2f} ({'converged' if worst <= 1 else 'NOT converged'})")


if __name__ == "__main__":
    main()
