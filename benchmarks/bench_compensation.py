"""Automatic compensation against the anchors (docs/compensation.md): for the paper's two damage cases and
single-leg damage of each leg, the lateral deviation at 2 m uncompensated, with the paper's
manual periods, found by each optimizer, and healthy; trials used and wall time.

Run: python benchmarks/bench_compensation.py [--cases fig12,fig13,RF,...] [--engine pybullet] [--out FILE]
Prints a markdown table (and writes it with --out).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

from controller import LEGS
from server.compensation import compensate
from server.backends.simulation import ENGINES
from server.compensation.space import Candidate
from server.experiments import TrialSettings, run_trial

CTR = "ctr_locked"
#: case -> (damage, uncompensated period, the paper's manual setting or None).
CASES = {
    "fig12": ({"RF": CTR, "RH": CTR, "LM": CTR}, 8, ((8, 5, 8), (False, False, True))),
    "fig13": ({"RH": CTR, "LM": CTR}, 4, ((5, 4, 6), (False, False, False))),
    **{leg: ({leg: CTR}, 4, None) for leg in LEGS},
}
RUNS = (("3 CPGs exhaustive", 3, "exhaustive"), ("6 CPGs SA", 6, "sa"), ("6 CPGs TPE", 6, "tpe"))


def deviation_cm(walk) -> str:
    dev = walk["lateral_deviation_m"] if isinstance(walk, dict) else walk.lateral_deviation_m
    return "did not arrive" if dev is None else f"{100 * abs(dev):.1f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cases", default=",".join(CASES))
    parser.add_argument("--runs", default=",".join(m for _, _, m in RUNS), help="exhaustive,sa,tpe")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--engine", choices=ENGINES, default=ENGINES[0])
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    runs = [r for r in RUNS if r[2] in args.runs.split(",")]
    lines = [
        "| case | period | healthy | uncompensated | paper's manual | " + " | ".join(f"{name} (setting, trials, wall s)" for name, _, _ in runs) + " |",
        "|---" * (5 + len(runs)) + "|",
    ]
    for case in args.cases.split(","):
        damage, period, manual = CASES[case]
        base = TrialSettings(engine=args.engine)
        healthy = run_trial(replace(base, periods=(period,) * 3), args.seed)
        cells = [case, str(period), deviation_cm(healthy)]
        found = []
        for name, n_cpgs, method in runs:
            t0 = time.perf_counter()
            result = compensate(damage, n_cpgs=n_cpgs, method=method, base_period=period, seed=args.seed,
                                workers=args.workers, base=base)
            found.append(result)
            print(f"{case} {name}: {result.best.label()} {deviation_cm(result.after)} cm, {result.search.evaluations} trials, {time.perf_counter() - t0:.0f} s", flush=True)
        cells.append(deviation_cm(found[0].before) if found else "")
        if manual:
            c = Candidate.from_setting(*manual)
            walk = run_trial(replace(base, periods=c.periods, synchronized=c.synchronized[1:],
                                     damage=tuple(sorted(damage.items()))), args.seed)
            cells.append(f"{c.label()}: {deviation_cm(walk)}")
        else:
            cells.append("–")
        for result in found:
            cells.append(f"{result.best.label()}: {deviation_cm(result.after)} ({result.search.evaluations}, {result.wall_time_s:.0f})")
        lines.append("| " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    table = "\n".join(lines)
    print(f"\nLateral deviation at 2 m, cm (absolute), seed {args.seed}, engine {args.engine}")
    print(table)
    if args.out:
        Path(args.out).write_text(table + "\n")


if __name__ == "__main__":
    main()
