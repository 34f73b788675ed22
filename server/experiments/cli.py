"""``hexapod-cpg experiment gaits|fig10|fig12|fig13|custom --trials 5 --seed S --out DIR``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from server.backends.simulation import ENGINES
from server.experiments.cross_engine import run_cross_engine
from server.experiments.runner import EXPERIMENTS, run_experiment
#: ``--engine`` value that runs every engine (server.experiments.cross_engine).
BOTH = "both"


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "experiment", help="run one of the paper's experiments in the simulator",
        description="\n".join(f"{k}: {v}" for k, v in EXPERIMENTS.items()),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("name", choices=list(EXPERIMENTS))
    parser.add_argument("--trials", type=int, default=5, help="trials per condition (default 5)")
    parser.add_argument("--seed", type=int, default=0, help="trial k uses seed S + k (default 0)")
    parser.add_argument("--out", type=Path, default=Path("out"), help="output directory (default ./out)")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: CPU count)")
    parser.add_argument("--distance", type=float, default=None, help="target distance, m (default 2.0)")
    parser.add_argument("--max-time", type=float, default=None, help="time limit per trial, s (default 300)")
    parser.add_argument("--settings", type=str, default=None, help="JSON settings for the custom experiment")
    parser.add_argument("--engine", choices=[*ENGINES, BOTH], default=None,
                        help=f"physics engine (default {ENGINES[0]}); {BOTH}: every engine on the same seeds, "
                             "side by side with the paper (OUT/NAME_engines.md, .csv, .png)")
    parser.add_argument("--sim", type=str, default=None,
                        help='JSON numerics for every condition, e.g. \'{"physics_dt_s": 0.001, "solver_iterations": 40}\' '
                             "(default: the engine's converged defaults; docs/simulation.md)")
    parser.add_argument("--physics", type=str, default=None,
                        help='JSON overrides of the physical model, e.g. \'{"servo.torque_cap_nm": 2.9}\' '
                             "(server/backends/physical_spec.py)")
    parser.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    overrides = {}
    if args.distance is not None:
        overrides["distance_m"] = args.distance
    if args.max_time is not None:
        overrides["max_time_s"] = args.max_time
    try:
        for name in ("sim", "physics"):
            if getattr(args, name) is not None:
                overrides[name] = json.loads(getattr(args, name))
        if args.engine not in (None, BOTH):
            overrides["engine"] = args.engine
        settings = json.loads(args.settings) if args.settings else None
        if args.engine == BOTH:
            _, table = run_cross_engine(
                args.name, trials=args.trials, seed=args.seed, settings=settings, out_dir=args.out,
                workers=args.workers, overrides=overrides or None, progress=lambda done, total: print(f"\r{done}/{total} trials", end="", file=sys.stderr, flush=True),
            )
            print(file=sys.stderr)
            print(table)
            return 0
        result = run_experiment(
            args.name, trials=args.trials, seed=args.seed, settings=settings, out_dir=args.out,
            workers=args.workers, overrides=overrides or None,
            progress=lambda done, total: print(f"\r{done}/{total} trials", end="", file=sys.stderr, flush=True),
        )
    except ValueError as exc:  # json.JSONDecodeError is a ValueError too
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(file=sys.stderr)
    print(result.table_md)
    for path in [result.csv, *result.figures]:
        print(path)
    return 0
