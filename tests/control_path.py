"""The control path under load, measured against a live server (tests/test_control_path.py,
benchmarks/bench_control_path.py): the robot walks, ``recordings`` record every update,
``readers`` WebSocket clients read telemetry and poll ``GET /api/state``, and meanwhile

- ``GET /api/state`` is timed from a separate client (latency percentiles);
- a REST e-stop is sent ``estops`` times: the time to its acknowledgement and the time
  until a telemetry frame shows ``estop: true`` (then it is cleared and the robot walks on);
- the loop's own jitter percentiles are read from the state at the end.

The readers run in a process of their own (``python tests/control_path.py URL N``): in the
probe's event loop they would delay the probe's own timings.
"""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys
import time

import httpx
import websockets

from live_server import LiveServer


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q / 100 * len(ordered)))]


class _Watcher:
    """A WebSocket reader that notes when a frame first shows the e-stop latched."""

    def __init__(self) -> None:
        self.frames = 0
        self.estop_seen: float | None = None
        self.connected = asyncio.Event()

    async def run(self, url: str, stop: asyncio.Event) -> None:
        async with websockets.connect(url, max_size=None, open_timeout=30) as ws:
            self.connected.set()
            while not stop.is_set():
                try:
                    message = json.loads(await asyncio.wait_for(ws.recv(), 0.5))
                except asyncio.TimeoutError:
                    continue
                if message.get("type") != "frame":
                    continue
                self.frames += 1
                if message["estop"] and self.estop_seen is None:
                    self.estop_seen = time.monotonic()


async def _poll_state(api: httpx.AsyncClient, stop: asyncio.Event, every_s: float) -> None:
    while not stop.is_set():
        await api.get("/api/state")
        await asyncio.sleep(every_s)


async def _readers(url: str, n: int) -> None:
    """``n`` WebSocket readers and ``n`` REST pollers (5 Hz) until stdin closes."""
    stop = asyncio.Event()
    watchers = [_Watcher() for _ in range(n)]
    limits = httpx.Limits(max_connections=n + 5)
    async with httpx.AsyncClient(base_url=url, timeout=60, limits=limits) as api:
        ws_url = "ws" + url.removeprefix("http") + "/ws"
        tasks = [asyncio.create_task(w.run(ws_url, stop)) for w in watchers]
        tasks += [asyncio.create_task(_poll_state(api, stop, 0.2)) for _ in range(n)]
        await asyncio.wait_for(asyncio.gather(*(w.connected.wait() for w in watchers)), 60)
        print("connected", flush=True)
        await asyncio.get_running_loop().run_in_executor(None, sys.stdin.read)
        stop.set()
        await asyncio.gather(*tasks)
    print(min(w.frames for w in watchers), flush=True)


async def _measure(server: LiveServer, recordings: int, duration_s: float, estops: int) -> dict:
    async with httpx.AsyncClient(base_url=server.url, headers=server.headers, timeout=30) as api:
        assert (await api.post("/api/start")).status_code == 200
        rec_ids = []
        for i in range(recordings):
            r = await api.post("/api/recordings", json={"name": f"load-{i}"})
            assert r.status_code == 201, r.text
            rec_ids.append(r.json()["id"])
        stop = asyncio.Event()
        watcher = _Watcher()
        watching = asyncio.create_task(watcher.run(server.ws_url, stop))
        await asyncio.wait_for(watcher.connected.wait(), 30)
        before = (await api.get("/api/state")).json()["loop"]
        state_ms: list[float] = []
        ack_ms: list[float] = []
        seen_ms: list[float] = []
        t_end = time.monotonic() + duration_s
        next_estop = time.monotonic() + duration_s / (estops + 1)
        while time.monotonic() < t_end:
            sent = time.monotonic()
            assert (await api.get("/api/state")).status_code == 200
            state_ms.append((time.monotonic() - sent) * 1e3)
            if time.monotonic() >= next_estop and len(ack_ms) < estops:
                next_estop += duration_s / (estops + 1)
                watcher.estop_seen = None
                sent = time.monotonic()
                r = await api.post("/api/estop")
                ack_ms.append((time.monotonic() - sent) * 1e3)
                assert r.status_code == 200, r.text
                while watcher.estop_seen is None and time.monotonic() - sent < 10:
                    await asyncio.sleep(0.002)
                seen_ms.append(((watcher.estop_seen or time.monotonic()) - sent) * 1e3)
                assert (await api.delete("/api/estop")).status_code == 200
                assert (await api.post("/api/start")).status_code == 200
            await asyncio.sleep(0.02)
        end = (await api.get("/api/state")).json()
        stop.set()
        await watching
        rows = [(await api.get(f"/api/recordings/{i}")).json()["rows"] for i in rec_ids]
    return {
        "state_ms_p50": percentile(state_ms, 50), "state_ms_p99": percentile(state_ms, 99),
        "state_ms_max": max(state_ms), "state_requests": len(state_ms),
        "estop_ack_ms": ack_ms, "estop_seen_ms": seen_ms,
        "loop_jitter_ms_p99": end["loop"]["jitter_ms_p99"],
        "loop_updates": end["loop"]["updates"] - before["updates"], "loop_errors": end["loop"]["errors"],
        "rows_min": min(rows, default=0),
    }


def measure(server: LiveServer, recordings: int = 10, readers: int = 30, duration_s: float = 10.0,
            estops: int = 5) -> dict:
    load = subprocess.Popen([sys.executable, __file__, server.url, str(readers)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    try:
        assert load.stdout.readline().strip() == "connected"
        result = asyncio.run(_measure(server, recordings, duration_s, estops))
        load.stdin.close()
        result["frames_min"] = int(load.stdout.readline())
        load.wait(30)
    finally:
        if load.poll() is None:
            load.kill()
            load.wait()
    return result


if __name__ == "__main__":
    asyncio.run(_readers(sys.argv[1], int(sys.argv[2])))
