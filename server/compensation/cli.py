"""``hexapod-cpg compensate``: search CPG settings for a damage case, print and save them."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from controller import LEGS
from server.backends.base import LegDamage
from server.backends.simulation import ENGINES


def run(args: argparse.Namespace) -> int:
    from server.compensation import compensate
    from server.compensation.report import write_report
    from server.experiments import TrialSettings

    legs = [leg.strip().upper() for leg in args.damage.split(",") if leg.strip()]
    unknown = [leg for leg in legs if leg not in LEGS]
    if unknown or not legs:
        print(f"--damage: legs must be among {', '.join(LEGS)}, got {args.damage!r}", file=sys.stderr)
        return 2

    def progress(done, total, best, cost):
        best_text = f"  best {best.label()}  cost {cost:.3f}" if best is not None else ""
        print(f"\r{done:4d}/{total} trials{best_text}", end="", file=sys.stderr, flush=True)

    result = compensate(
        {leg: args.mode for leg in legs}, n_cpgs=args.cpgs, method=args.method, base_period=args.period,
        budget=args.budget, seed=args.seed, workers=args.workers, ray_address=args.ray, progress=progress,
        base=TrialSettings(engine=args.engine),
    )
    print(file=sys.stderr)
    data = result.to_dict()
    before, after = data["before"], data["after"]
    print(f"damage {', '.join(f'{leg} {mode}' for leg, mode in data['damage'].items())}; {data['n_cpgs']} CPGs; "
          f"{data['method']}; engine {args.engine}")
    print(f"best setting  {data['best']['label']}  (periods {data['best']['periods']}, synchronized {data['best']['synchronized']})")
    for name, walk in (("uncompensated", before), ("compensated", after)):
        dev = walk["lateral_deviation_m"]
        dev_text = f"{100 * dev:+.1f} cm" if dev is not None else "did not arrive"
        print(f"{name:>14}: {walk['setting']['label']:>10}  lateral deviation at 2 m {dev_text}, heading {walk['heading_change_deg']:+.1f}°, speed {100 * walk['mean_speed_m_s']:.1f} cm/s")
    print(f"{data['trials']} trials in {data['wall_time_s']:.1f} s wall")
    if args.json:
        print(json.dumps(data))
    if args.out:
        for path in write_report(result, Path(args.out)):
            print(path)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "compensate", help="find CPG periods that walk a damaged robot straight again",
        description="Search the CPG settings (master period, each client synchronized or at its own period) "
                    "that walk the robot with the --damage legs broken straightest over 2 m in the simulator, "
                    "and print the walk before and after (docs/compensation.md).")
    p.add_argument("--damage", required=True, help="damaged legs, e.g. RF,RH,LM")
    p.add_argument("--mode", default=LegDamage.CTR_LOCKED.value, choices=[m.value for m in LegDamage],
                   help="how the --damage legs are broken (default ctr_locked: the paper's damage)")
    p.add_argument("--cpgs", type=int, default=3, choices=(3, 6),
                   help="CPG network searched: 3 (one per leg pair, 180 settings) or 6 (one per leg); default 3")
    p.add_argument("--method", default="auto", choices=("auto", "exhaustive", "sa", "tpe"),
                   help="auto: exhaustive for 3 CPGs, tpe for 6")
    p.add_argument("--period", type=int, default=4, choices=(4, 5, 6, 8, 9), help="the uncompensated gait period")
    p.add_argument("--budget", type=int, default=None, help="trials for sa/tpe")
    p.add_argument("--engine", choices=ENGINES, default=ENGINES[0],
                   help=f"physics engine of the trials (default {ENGINES[0]}; docs/simulation.md)")
    p.add_argument("--seed", type=int, default=0, help="seed of the trials' perturbations and of sa/tpe (default 0)")
    p.add_argument("--workers", type=int, default=2, help="local worker processes (or Ray CPUs with --ray local)")
    p.add_argument("--ray", default=None, metavar="ADDRESS", help="run trials as Ray tasks: auto, host:port, or local")
    p.add_argument("--out", default=None, help="directory for result.json and the before/after trajectory figure")
    p.add_argument("--json", action="store_true", help="print the result as JSON (without --out)")
    p.set_defaults(func=run)
