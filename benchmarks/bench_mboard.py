"""Full MBoard update cycles per second over a pty, and what the 57600-baud link allows.

One cycle = MBoardRobot.apply: the 34-byte motor frame, the 2-byte sensor request and the
33-byte reply (amosii.md §8), against the board emulator running in its own process (as the
board would). A pty does not throttle to the baud rate, so this measures the driver and the
emulator; the real link's ceiling is computed from the bytes per cycle.

    python benchmarks/bench_mboard.py [--cycles 5000]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from controller import LocomotionController  # noqa: E402
from server.backends.mboard import MBoardRobot  # noqa: E402
from server.backends.mboard_protocol import (  # noqa: E402
    BAUD_RATE,
    BITS_PER_BYTE_ON_WIRE,
    BYTES_PER_CYCLE,
    LINK_CYCLES_PER_S,
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=5000)
    args = parser.parse_args()

    # The commands of a real gait, computed beforehand so only the link is timed.
    ctrl = LocomotionController(n_cpgs=3, period=4)
    commands = np.array([ctrl.step().copy() for _ in range(args.cycles)])

    with tempfile.TemporaryDirectory() as tmp:
        emulator = subprocess.Popen(
            [sys.executable, "-m", "server.cli", "mboard-emulator", "--link", f"{tmp}/tty"],
            cwd=REPO, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        try:
            device = next(line.split()[1] for line in emulator.stdout if line.startswith("device "))
            robot = MBoardRobot(device, start_ramp_s=0.0, watchdog_timeout_s=10.0)
            robot.reset()
            for u in commands[:200]:  # warm-up
                robot.apply(u)
            latencies = np.empty(args.cycles)
            cpu0, wall0 = time.process_time(), time.perf_counter()
            for i, u in enumerate(commands):
                start = time.perf_counter()
                obs = robot.apply(u)
                latencies[i] = time.perf_counter() - start
                assert obs.connected, robot.last_error
            wall = time.perf_counter() - wall0
            cpu = time.process_time() - cpu0
            faults = robot.counters["faults"]
            robot.close()
        finally:
            emulator.stdin.write("quit\n")
            emulator.stdin.close()
            emulator.wait(10)

    wire_ms = BYTES_PER_CYCLE * BITS_PER_BYTE_ON_WIRE / BAUD_RATE * 1e3
    print(f"cycles over a pty:        {args.cycles} in {wall:.2f} s = {args.cycles / wall:.0f} cycles/s "
          f"(goal >= 500), {faults} faults")
    print(f"cycle latency:            p50 {np.percentile(latencies, 50) * 1e3:.3f} ms, "
          f"p99 {np.percentile(latencies, 99) * 1e3:.3f} ms, max {latencies.max() * 1e3:.3f} ms")
    print(f"driver CPU per cycle:     {cpu / args.cycles * 1e6:.0f} us")
    print(f"bytes per cycle:          {BYTES_PER_CYCLE} (34 motor frame + 2 request + 33 reply)")
    print(f"57600 baud 8N1:           {BAUD_RATE // BITS_PER_BYTE_ON_WIRE} bytes/s -> {wire_ms:.2f} ms a cycle "
          f"on the wire -> at most {LINK_CYCLES_PER_S:.1f} full cycles/s")
    for rate_hz in (10, 20, 30, 50, 80):
        print(f"  controller at {rate_hz:3d} Hz uses {rate_hz / LINK_CYCLES_PER_S:5.0%} of the link")


if __name__ == "__main__":
    main()
