"""Headless real-time factor of the simulator (issue 3, goal: ≥ 50× real time with the
controller, controller overhead ≤ 25 % of an update). One process, one core.

Prints simulated seconds per wall second for: bare physics stepping of the model
(``pybullet.stepSimulation`` only), the backend (``SimRobot.apply``: servo targets, physics,
observation), and controller + backend (``LocomotionController.step`` + ``apply``), each
on a walking tripod, and the controller's share of an update. Each figure is the best of
``--repeats`` runs, since a shared machine only ever slows a run down.

    python benchmarks/bench_sim.py [--seconds 30] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

import pybullet

from controller import LocomotionController
from server.backends.sim import SimRobot


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=30.0, help="simulated seconds per measurement")
    parser.add_argument("--repeats", type=int, default=3, help="runs per measurement; the fastest counts")
    args = parser.parse_args()

    ctrl = LocomotionController(n_cpgs=3, period=4)
    for _ in range(1200):  # into the periodic tripod, as the experiments do
        ctrl.step()
    robot = SimRobot()
    updates = int(args.seconds / robot.control_dt_s)
    best = {"controller": float("inf"), "backend": float("inf"), "full": float("inf"), "bare": float("inf")}

    for _ in range(args.repeats):
        t0 = time.perf_counter()
        commands = [ctrl.step().copy() for _ in range(updates)]
        best["controller"] = min(best["controller"], time.perf_counter() - t0)

        robot.reset(0)
        t0 = time.perf_counter()
        for u in commands:
            robot.apply(u)
        best["backend"] = min(best["backend"], time.perf_counter() - t0)

        robot.reset(0)
        t0 = time.perf_counter()
        for _ in range(updates):
            robot.apply(ctrl.step())
        best["full"] = min(best["full"], time.perf_counter() - t0)

        # Bare physics of the same walking model: the motors keep their last targets.
        client = robot.physics_client
        t0 = time.perf_counter()
        for _ in range(updates * robot.substeps):
            pybullet.stepSimulation(physicsClientId=client)
        best["bare"] = min(best["bare"], time.perf_counter() - t0)
    robot.close()

    sim_s = updates * robot.control_dt_s
    print(f"simulated {sim_s:.0f} s per run, best of {args.repeats}; control {1 / robot.control_dt_s:.0f} Hz, "
          f"physics {1 / robot.physics_dt_s:.0f} Hz")
    print(f"bare physics          {sim_s / best['bare']:7.1f} x real time")
    print(f"backend (apply)       {sim_s / best['backend']:7.1f} x real time")
    print(f"controller + backend  {sim_s / best['full']:7.1f} x real time   (goal >= 50)")
    print(f"controller + backend speed / bare physics speed: {best['bare'] / best['full']:.2f}")
    print(f"controller share of an update: {100 * best['controller'] / best['full']:.1f} %   (goal <= 25 %)")
    print(f"controller alone: {1e6 * best['controller'] / updates:.0f} us per update")


if __name__ == "__main__":
    main()
