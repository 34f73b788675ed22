"""Telemetry fan-out benchmark of the control server (docs/api.md, "Performance").

Starts ``hexapod-cpg serve`` in a subprocess, connects ``--clients`` WebSocket clients, one of
which completes the handshake and then never reads (its socket fills up), lets the robot
walk, and prints:

- the loop's achieved rate against its target (from the server's own measurement and from
  its update counter over the run), jitter p50/p99 and overruns;
- frames per second received by each reading client (min / median);
- latency from a REST period change to its first appearance in telemetry (p50 / p99 / max).

    python benchmarks/bench_ws.py --clients 20 --duration 10
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import httpx
import websockets

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from live_server import LiveServer, stalled_client  # noqa: E402


class Reader:
    def __init__(self) -> None:
        self.frames = 0
        self.latest_period: int | None = None
        self.changed = asyncio.Event()

    async def run(self, url: str, stop: asyncio.Event) -> None:
        async with websockets.connect(url, max_size=None) as ws:
            while not stop.is_set():
                try:
                    message = json.loads(await asyncio.wait_for(ws.recv(), 1.0))
                except asyncio.TimeoutError:
                    continue
                if message.get("type") != "frame":
                    continue
                self.frames += 1
                period = message["cpgs"][1]["period"]
                if period != self.latest_period:
                    self.latest_period = period
                    self.changed.set()


async def measure(server: LiveServer, n_clients: int, duration_s: float, n_changes: int) -> dict:
    stalled = stalled_client(server.port)
    readers = [Reader() for _ in range(n_clients - 1)]
    async with httpx.AsyncClient(base_url=server.url, headers=server.headers, timeout=10) as api:
        await api.post("/api/start")
        await api.patch("/api/cpgs/1", json={"period": 5, "synchronized": False})
        stop = asyncio.Event()
        tasks = [asyncio.create_task(r.run(server.ws_url, stop)) for r in readers]
        await asyncio.sleep(1.0)  # everyone connected and streaming
        start_state = (await api.get("/api/state")).json()
        t_start = time.monotonic()
        frames_start = [r.frames for r in readers]
        latencies = []
        probe = readers[0]
        for k in range(n_changes):
            await asyncio.sleep(duration_s / (n_changes + 1))
            period = 6 if k % 2 == 0 else 5
            probe.changed.clear()
            sent = time.monotonic()
            await api.patch("/api/cpgs/1", json={"period": period})
            while probe.latest_period != period:
                await asyncio.wait_for(probe.changed.wait(), 5.0)
                probe.changed.clear()
            latencies.append((time.monotonic() - sent) * 1e3)
        await asyncio.sleep(max(0.0, t_start + duration_s - time.monotonic()))
        wall = time.monotonic() - t_start
        end_state = (await api.get("/api/state")).json()
        fps = [(r.frames - f0) / wall for r, f0 in zip(readers, frames_start)]
        stop.set()
        await asyncio.gather(*tasks)
    stalled.close()
    loop = end_state["loop"]
    latencies.sort()
    return {
        "target_hz": loop["target_hz"],
        "rate_hz_reported": loop["rate_hz"],
        "rate_hz_counted": (end_state["loop"]["updates"] - start_state["loop"]["updates"]) / wall,
        "jitter_ms_p50": loop["jitter_ms_p50"],
        "jitter_ms_p99": loop["jitter_ms_p99"],
        "overruns": loop["overruns"] - start_state["loop"]["overruns"],
        "fps_min": min(fps),
        "fps_median": statistics.median(fps),
        "latency_ms_p50": latencies[len(latencies) // 2],
        "latency_ms_p99": latencies[min(len(latencies) - 1, int(0.99 * len(latencies)))],
        "latency_ms_max": latencies[-1],
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--clients", type=int, default=20)
    parser.add_argument("--duration", type=float, default=10.0, help="measured seconds")
    parser.add_argument("--changes", type=int, default=20, help="REST period changes to time")
    parser.add_argument("--speed", default="1", help="simulator speed factor (target rate = 20 Hz x speed)")
    parser.add_argument("--no-viser", action="store_true", help="without the 3D view")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as data, \
            LiveServer(Path(data), "--speed", args.speed, viser=not args.no_viser) as server:
        r = asyncio.run(measure(server, args.clients, args.duration, args.changes))
    within = abs(r["rate_hz_counted"] - r["target_hz"]) / r["target_hz"] * 100
    print(f"clients: {args.clients} ({args.clients - 1} reading, 1 never reading), viser: {not args.no_viser}")
    print(f"loop: target {r['target_hz']:.1f} Hz, achieved {r['rate_hz_counted']:.2f} Hz counted "
          f"({within:.1f}% off), {r['rate_hz_reported']:.2f} Hz reported; jitter p50 {r['jitter_ms_p50']:.2f} ms, "
          f"p99 {r['jitter_ms_p99']:.2f} ms; overruns {r['overruns']}")
    print(f"telemetry per reading client: min {r['fps_min']:.1f} fps, median {r['fps_median']:.1f} fps")
    print(f"REST period change -> telemetry: p50 {r['latency_ms_p50']:.1f} ms, p99 {r['latency_ms_p99']:.1f} ms, "
          f"max {r['latency_ms_max']:.1f} ms ({args.changes} changes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
