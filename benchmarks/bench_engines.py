"""Real-time factor of every physics engine side by side, and what costs what, in one run
(docs/simulation.md, "Speed"). One process, one core, each engine at its default
(converged) numerics unless ``--physics-dt`` / ``--solver-iterations`` say otherwise.

For each engine of ``server.backends.simulation.ENGINES``, on the same walking tripod:
controller + backend (``LocomotionController.step`` + ``apply``), the backend alone (servo
targets, physics, observation), bare physics stepping of the same model after the walk (the
engine's own step call only, the servos holding their last targets: the robot stands, which
for MuJoCo costs less than half of walking per step) and the same with one solver
iteration (what the constraint solver costs); then the controller alone. Simulated seconds per wall second; each figure the best of
``--repeats`` rounds, the engines taking turns within a round, since a shared machine only
ever slows a run down and slows both alike.

    python benchmarks/bench_engines.py [--seconds 20] [--repeats 3] [--engine mujoco ...]
        [--physics-dt 0.002] [--solver-iterations 20]
"""

from __future__ import annotations

import argparse
import time

from controller import LocomotionController
from server.backends.simulation import ENGINES, open_sim_robot


def bare_stepper(robot, iterations: int):
    """A function stepping ``robot``'s physics n times with nothing else, its solver at
    ``iterations`` meanwhile (engine specific), the robot's own setting again after."""
    if robot.engine == "pybullet":
        import pybullet

        client = robot.physics_client

        def iterate(k: int) -> None:
            pybullet.setPhysicsEngineParameter(numSolverIterations=k, physicsClientId=client)

        def step(n: int) -> None:
            for _ in range(n):
                pybullet.stepSimulation(physicsClientId=client)
    else:
        import mujoco

        def iterate(k: int) -> None:
            robot.model.opt.iterations = k

        def step(n: int) -> None:
            mujoco.mj_step(robot.model, robot.data, nstep=n)

    def bare(n: int) -> None:
        iterate(iterations)
        step(n)
        iterate(robot.solver_iterations)

    return bare


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per measurement")
    parser.add_argument("--repeats", type=int, default=3, help="rounds; the fastest of each counts")
    parser.add_argument("--engine", action="append", choices=ENGINES, help="engines to run (default: all)")
    parser.add_argument("--physics-dt", type=float, default=None, help="physics step, s (default: each engine's)")
    parser.add_argument("--solver-iterations", type=int, default=None, help="default: each engine's")
    args = parser.parse_args()
    engines = args.engine or list(ENGINES)

    ctrl = LocomotionController(n_cpgs=3, period=4)
    for _ in range(1200):  # into the periodic tripod, as the experiments do
        ctrl.step()
    robots = {e: open_sim_robot(e, physics_dt_s=args.physics_dt, solver_iterations=args.solver_iterations)
              for e in engines}
    updates = int(args.seconds / robots[engines[0]].control_dt_s)
    keys = ("full", "backend", "bare", "bare_1")
    best = {e: dict.fromkeys(keys, float("inf")) for e in engines}
    controller_s = float("inf")

    def timed(engine: str, key: str, fn) -> None:
        t0 = time.perf_counter()
        fn()
        best[engine][key] = min(best[engine][key], time.perf_counter() - t0)

    for _ in range(args.repeats):
        t0 = time.perf_counter()
        commands = [ctrl.step().copy() for _ in range(updates)]
        controller_s = min(controller_s, time.perf_counter() - t0)
        for engine, robot in robots.items():
            # The controller carries on from where the last engine left it: the same tripod.
            robot.reset(0)
            timed(engine, "full", lambda: [robot.apply(ctrl.step()) for _ in range(updates)])
            robot.reset(0)
            timed(engine, "backend", lambda: [robot.apply(u) for u in commands])
            for key, iterations in (("bare", robot.solver_iterations), ("bare_1", 1)):
                step = bare_stepper(robot, iterations)
                timed(engine, key, lambda: step(updates * robot.substeps))

    sim_s = updates * robots[engines[0]].control_dt_s
    print(f"simulated {sim_s:.0f} s per measurement, best of {args.repeats} rounds; x real time (one core)")
    print("| engine | physics step | solver iterations | controller + backend | backend | bare physics (standing) "
          "| bare, 1 iteration | bare µs per physics step |")
    print("|---|---|---|---|---|---|---|---|")
    for engine, robot in robots.items():
        b = best[engine]
        steps = updates * robot.substeps
        print(f"| {engine} | {robot.physics_dt_s * 1e3:g} ms | {robot.solver_iterations} | "
              f"{sim_s / b['full']:.1f} | {sim_s / b['backend']:.1f} | {sim_s / b['bare']:.1f} | "
              f"{sim_s / b['bare_1']:.1f} | {1e6 * b['bare'] / steps:.0f} |")
        robot.close()
    print(f"controller alone: {1e6 * controller_s / updates:.0f} µs per update")
    if len(engines) == 2:
        a, b = engines
        print(f"controller + backend, {b} / {a}: {best[a]['full'] / best[b]['full']:.1f}x")


if __name__ == "__main__":
    main()
