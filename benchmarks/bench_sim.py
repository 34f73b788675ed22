"""Headless real-time factor of the simulator (issue 3, goal: ≥ 50× real time with the
controller, controller overhead ≤ 25 % of an update). One process, one core.

Prints simulated seconds per wall second for: bare physics stepping of the model
(``pybullet.stepSimulation`` only), the backend (``SimRobot.apply``: servo targets, physics,
observation), and controller + backend (``LocomotionController.step`` + ``apply``), each
on a walking tripod, and the controller's share of an update.

    python benchmarks/bench_sim.py [--seconds 60]
"""

from __future__ import annotations

import argparse
import time

import pybullet

from controller import LocomotionController
from server.backends.sim import SimRobot


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per measurement")
    args = parser.parse_args()

    ctrl = LocomotionController(n_cpgs=3, period=4)
    for _ in range(1200):  # into the periodic tripod, as the experiments do
        ctrl.step()
    robot = SimRobot()
    updates = int(args.seconds / robot.control_dt_s)

    # Controller alone (for its share of an update).
    t0 = time.perf_counter()
    commands = [ctrl.step().copy() for _ in range(updates)]
    controller_s = time.perf_counter() - t0

    # Backend on precomputed commands.
    robot.reset(0)
    t0 = time.perf_counter()
    for u in commands:
        robot.apply(u)
    backend_s = time.perf_counter() - t0

    # Controller + backend, the way a trial runs.
    robot.reset(0)
    t0 = time.perf_counter()
    for _ in range(updates):
        robot.apply(ctrl.step())
    full_s = time.perf_counter() - t0

    # Bare physics of the same model: the motors keep their last targets.
    client = robot.physics_client
    steps = updates * robot.substeps
    t0 = time.perf_counter()
    for _ in range(steps):
        pybullet.stepSimulation(physicsClientId=client)
    bare_s = time.perf_counter() - t0
    robot.close()

    sim_s = updates * robot.control_dt_s
    print(f"simulated {sim_s:.0f} s, control {1 / robot.control_dt_s:.0f} Hz, physics {1 / robot.physics_dt_s:.0f} Hz")
    print(f"bare physics          {sim_s / bare_s:7.1f} x real time")
    print(f"backend (apply)       {sim_s / backend_s:7.1f} x real time")
    print(f"controller + backend  {sim_s / full_s:7.1f} x real time   (goal >= 50)")
    print(f"controller + backend / bare physics speed: {bare_s / full_s:.2f}")
    print(f"controller share of an update: {100 * controller_s / full_s:.1f} %   (goal <= 25 %)")
    print(f"controller alone: {1e6 * controller_s / updates:.0f} us per update")


if __name__ == "__main__":
    main()
