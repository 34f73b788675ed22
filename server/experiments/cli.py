"""``hexapod-cpg experiment gaits|fig10|fig12|fig13|custom --trials 5 --seed S --out DIR``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from server.backends.simulation import ENGINES
from server.experiments.robustness import markdown_table, run_robustness
from server.experiments.cross_engine import run_cross_engine
from server.experiments.runner import EXPERIMENTS, run_experiment

ROBUSTNESS = ("which claims of the paper hold across the plausible range of each unmeasured physical parameter "
              "(one at a time and a Latin hypercube); --trials per condition, default 2")
#: ``--engine`` value that runs every engine (server.experiments.cross_engine).
BOTH = "both"


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "experiment", help="run one of the paper's experiments in the simulator",
        description="\n".join(f"{k}: {v}" for k, v in {**EXPERIMENTS, "robustness": ROBUSTNESS}.items()),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("name", choices=[*EXPERIMENTS, "robustness"])
    parser.add_argument("--trials", type=int, default=None, help="trials per condition (default 5; robustness 2)")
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
    sweep = parser.add_argument_group("robustness")
    sweep.add_argument("--levels", type=int, default=3, help="values per parameter, one at a time (default 3)")
    sweep.add_argument("--samples", type=int, default=20, help="Latin-hypercube points (default 20)")
    sweep.add_argument("--parameters", default=None,
                       help="comma-separated parameters to sweep (default: all; see server/experiments/robustness.py)")
    sweep.add_argument("--ray", default=None, metavar="ADDRESS",
                       help="run trials as Ray tasks: auto, host:port, or local (default: local processes)")
    parser.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    if args.name == "robustness":
        return _robustness(args)
    try:
        overrides = _overrides(args)
        if args.physics is not None:
            overrides["physics"] = json.loads(args.physics)
        if args.engine not in (None, BOTH):
            overrides["engine"] = args.engine
        settings = json.loads(args.settings) if args.settings else None
        if args.engine == BOTH:
            _, table = run_cross_engine(
                args.name, trials=args.trials or 5, seed=args.seed, settings=settings, out_dir=args.out,
                workers=args.workers, overrides=overrides or None, progress=_progress,
            )
            print(file=sys.stderr)
            print(table)
            return 0
        result = run_experiment(
            args.name, trials=args.trials or 5, seed=args.seed, settings=settings, out_dir=args.out,
            workers=args.workers, overrides=overrides or None, progress=_progress,
        )
    except ValueError as exc:  # json.JSONDecodeError is a ValueError too
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(file=sys.stderr)
    print(result.table_md)
    for path in [result.csv, *result.figures]:
        print(path)
    return 0


def _overrides(args: argparse.Namespace) -> dict:
    """What applies to every trial of any experiment: distance, time limit, numerics."""
    overrides = {}
    if args.distance is not None:
        overrides["distance_m"] = args.distance
    if args.max_time is not None:
        overrides["max_time_s"] = args.max_time
    if args.sim is not None:
        overrides["sim"] = json.loads(args.sim)
    return overrides


def _progress(done: int, total: int) -> None:
    print(f"\r{done}/{total} trials", end="", file=sys.stderr, flush=True)


def _robustness(args: argparse.Namespace) -> int:
    try:
        result = run_robustness(
            engine=args.engine or ENGINES[0], trials=args.trials or 2, seed=args.seed, levels=args.levels,
            samples=args.samples, parameters=tuple(args.parameters.split(",")) if args.parameters else None,
            overrides=_overrides(args), workers=args.workers or 2, ray_address=args.ray, out_dir=args.out,
            progress=_progress,
        )
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(file=sys.stderr)
    print(markdown_table(result))
    return 0
