"""Headless real-time factor of the PyBullet engine and what costs what. One process, one core.

Prints simulated seconds per wall second on a walking tripod for: the controller + backend
(``LocomotionController.step`` + ``PyBulletRobot.apply``: servo targets, physics,
observation), the backend alone, bare physics stepping of the same walking model
(``pybullet.stepSimulation`` only, the servos' PD and the foot springs still evaluated in
C++ every step), bare stepping with one solver iteration (what the constraint solver costs)
and the per-step cost of each. Each figure is the best of ``--repeats`` runs, since a shared
machine only ever slows a run down.

    python benchmarks/bench_sim.py [--seconds 20] [--repeats 3] [--physics-dt 0.002]
"""

from __future__ import annotations

import argparse
import time

import pybullet

from controller import LocomotionController
from server.backends.sim_pybullet import PyBulletRobot


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per measurement")
    parser.add_argument("--repeats", type=int, default=3, help="runs per measurement; the fastest counts")
    parser.add_argument("--physics-dt", type=float, default=None, help="physics step, s (default: the engine's)")
    args = parser.parse_args()

    ctrl = LocomotionController(n_cpgs=3, period=4)
    for _ in range(1200):  # into the periodic tripod, as the experiments do
        ctrl.step()
    robot = PyBulletRobot(physics_dt_s=args.physics_dt)
    client = robot.physics_client
    updates = int(args.seconds / robot.control_dt_s)
    steps = updates * robot.substeps
    best = dict.fromkeys(("controller", "backend", "full", "bare", "bare_1_iteration"), float("inf"))

    def timed(key: str, fn) -> None:
        t0 = time.perf_counter()
        fn()
        best[key] = min(best[key], time.perf_counter() - t0)

    def bare(iterations: int) -> None:
        robot.reset(0)
        for _ in range(updates // 2):  # into the walk, so the feet make and break contact
            robot.apply(ctrl.step())
        pybullet.setPhysicsEngineParameter(numSolverIterations=iterations, physicsClientId=client)
        t0 = time.perf_counter()
        for _ in range(steps):
            pybullet.stepSimulation(physicsClientId=client)
        return time.perf_counter() - t0

    for _ in range(args.repeats):
        commands: list = []
        timed("controller", lambda: commands.extend(ctrl.step().copy() for _ in range(updates)))
        robot.reset(0)
        timed("backend", lambda: [robot.apply(u) for u in commands])
        robot.reset(0)
        timed("full", lambda: [robot.apply(ctrl.step()) for _ in range(updates)])
        best["bare"] = min(best["bare"], bare(robot.solver_iterations))
        best["bare_1_iteration"] = min(best["bare_1_iteration"], bare(1))
    robot.close()

    sim_s = updates * robot.control_dt_s
    print(f"simulated {sim_s:.0f} s per run, best of {args.repeats}; control {1 / robot.control_dt_s:.0f} Hz, "
          f"physics step {robot.physics_dt_s * 1e3:g} ms ({robot.substeps} per update), "
          f"{robot.solver_iterations} solver iterations")
    for key, label in (("full", "controller + backend"), ("backend", "backend (apply)"), ("bare", "bare physics"),
                       ("bare_1_iteration", "bare physics, 1 solver iteration")):
        print(f"{label:34s} {sim_s / best[key]:7.1f} x real time   {1e6 * best[key] / steps:6.0f} us per physics step")
    print(f"controller alone: {1e6 * best['controller'] / updates:.0f} us per update "
          f"({100 * best['controller'] / best['full']:.1f} % of an update)")
    print(f"python per update outside stepping: {1e6 * (best['backend'] - best['bare']) / updates:.0f} us")


if __name__ == "__main__":
    main()
