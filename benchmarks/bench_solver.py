"""Speed against accuracy of PyBullet's constraint solver for this model (issue 3).

For each solver setting (iterations per physics step × inner iterations over the joint
rows, ``SimRobot(solver_iterations=, joint_solver_iterations=)``) prints the real-time
factor of controller + backend on a walking tripod (one core, best of ``--repeats``, all
settings interleaved so a busy machine slows them alike) and the constraint residual the
solver leaves (PyBullet's ``reportSolverAnalytics``: remaining squared velocity error of the
island, median and 90th percentile over every physics step) on the Fig. 13 damage (RH, LM
CTr-locked, tripod), the case whose heading depends most on it.

    python benchmarks/bench_solver.py [--seconds 20] [--repeats 3] [--settings 10x4,50x1,...]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pybullet

from controller import LocomotionController
from server.backends.base import LegDamage
from server.backends.sim import SimRobot
from server.warmup import warm_up

DEFAULT_SETTINGS = "10x4,8x4,10x2,20x1,50x1,100x1,200x1,40x4"


def _tripod() -> LocomotionController:
    ctrl = LocomotionController(n_cpgs=3, period=4)
    warm_up(ctrl)
    return ctrl


def residuals(robot: SimRobot, commands: list[np.ndarray]) -> np.ndarray:
    """Remaining solver residual of every physics step while ``robot`` runs ``commands``."""
    pybullet.setPhysicsEngineParameter(reportSolverAnalytics=1, physicsClientId=robot.physics_client)
    out = []
    step = pybullet.stepSimulation

    def recording_step(**kwargs):
        islands = step(**kwargs)
        out.append(max(island["remainingResidual"] for island in islands))
        return islands

    pybullet.stepSimulation = recording_step  # the backend calls it through the module
    try:
        for u in commands:
            robot.apply(u)
    finally:
        pybullet.stepSimulation = step
    return np.array(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per measurement")
    parser.add_argument("--repeats", type=int, default=3, help="runs per setting; the fastest counts")
    parser.add_argument("--settings", default=DEFAULT_SETTINGS, help="comma-separated ITERATIONSxINNER")
    args = parser.parse_args()
    settings = [tuple(int(x) for x in s.split("x")) for s in args.settings.split(",")]

    robots = {s: SimRobot(solver_iterations=s[0], joint_solver_iterations=s[1]) for s in settings}
    updates = int(args.seconds / robots[settings[0]].control_dt_s)
    best = dict.fromkeys(settings, float("inf"))
    for _ in range(args.repeats):
        for s, robot in robots.items():
            ctrl = _tripod()
            robot.reset(0)
            t0 = time.perf_counter()
            for _ in range(updates):
                robot.apply(ctrl.step())
            best[s] = min(best[s], time.perf_counter() - t0)

    print(f"{args.seconds:.0f} s simulated per run, best of {args.repeats}; residual on the Fig. 13 damage")
    print("| iterations × inner | real time (×) | residual median | residual p90 |")
    print("|---|---|---|---|")
    for s, robot in robots.items():
        ctrl = _tripod()
        for leg in ("RH", "LM"):
            robot.set_damage(leg, LegDamage.CTR_LOCKED)
        robot.reset(0)
        r = residuals(robot, [ctrl.step().copy() for _ in range(updates)])
        print(f"| {s[0]} × {s[1]} | {args.seconds / best[s]:.1f} | {np.median(r):.1e} | {np.percentile(r, 90):.1e} |")
        robot.close()


if __name__ == "__main__":
    main()
