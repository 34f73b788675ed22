"""Cost of one LocomotionController update for 1, 3 and 6 CPGs on one core.

Goal (README, "The controller"): <= 50 µs per update of the full 3-CPG pipeline.
Run: python benchmarks/bench_controller.py [--updates N]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from controller import LocomotionController


def time_updates(n_cpgs: int, updates: int, repeats: int) -> list[float]:
    ctrl = LocomotionController(n_cpgs=n_cpgs, period=4)
    for _ in range(1000):
        ctrl.step()
    per_update_us = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(updates):
            ctrl.step()
        per_update_us.append((time.perf_counter() - t0) / updates * 1e6)
    return per_update_us


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--updates", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    print(f"{'CPGs':>5} {'best µs/update':>15} {'median µs/update':>17} {'updates/s (best)':>17}")
    for n in (1, 3, 6):
        runs = time_updates(n, args.updates, args.repeats)
        print(f"{n:>5} {min(runs):>15.1f} {statistics.median(runs):>17.1f} {1e6 / min(runs):>17.0f}")


if __name__ == "__main__":
    main()
