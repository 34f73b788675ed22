"""The control loop's own statistics with and without the embedded 3D view (docs/api.md,
"3D view"): a paced server at 20 Hz, measured with no page, with one dashboard tab and its
3D view (headless Chromium, software WebGL: the costly case), and with that tab plus 20
WebSocket telemetry clients. Each condition on a fresh server; ``--hog`` adds a process
spinning on one core for the whole run (a busy machine); ``--only N`` runs condition N
(0, 1, 2) alone.

    python benchmarks/bench_view3d.py --duration 300 [--hog] [--only 2]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import tempfile
import threading
import time
from contextlib import ExitStack
from pathlib import Path

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from conftest import CHROMIUM, CHROMIUM_ARGS  # noqa: E402
from live_server import LiveServer  # noqa: E402
from playwright.sync_api import sync_playwright  # noqa: E402

CONDITIONS = (("no page", False, 0), ("dashboard + 3D view", True, 0), ("dashboard + 3D view + 20 WebSocket clients", True, 20))


def readers(url: str, n: int, stop: threading.Event) -> list[threading.Thread]:
    def read() -> None:
        with connect(url, open_timeout=10) as ws:
            try:
                while not stop.is_set():
                    ws.recv(timeout=5)
            except ConnectionClosed:
                pass  # the server went first at the end of a condition

    threads = [threading.Thread(target=read, daemon=True) for _ in range(n)]
    for t in threads:
        t.start()
    return threads


def spin() -> None:
    """A CPU hog: one busy core (the first), forever."""
    os.sched_setaffinity(0, {0})
    while True:
        pass


def measure(page: bool, clients: int, duration_s: float, warmup_s: float) -> dict:
    with tempfile.TemporaryDirectory() as data, ExitStack() as stack:
        server = stack.enter_context(LiveServer(Path(data), viser=True))
        api = stack.enter_context(server.client())
        api.post("/api/start").raise_for_status()
        stop = threading.Event()
        stack.callback(stop.set)
        if page:
            browser = stack.enter_context(sync_playwright()).chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            stack.callback(browser.close)
            tab = browser.new_page(viewport={"width": 1440, "height": 900})
            tab.goto(server.url + "/")
            tab.frame_locator("#viser").locator("canvas").first.wait_for(timeout=30_000)
        readers(server.ws_url, clients, stop)
        time.sleep(warmup_s)
        before = api.get("/api/state").json()["loop"]
        time.sleep(duration_s)
        after = api.get("/api/state").json()["loop"]
    return {"rate_hz": (after["updates"] - before["updates"]) / duration_s, "jitter_ms_p50": after["jitter_ms_p50"],
            "jitter_ms_p99": after["jitter_ms_p99"], "overruns": after["overruns"] - before["overruns"]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=30.0, help="measured seconds per condition")
    parser.add_argument("--warmup", type=float, default=8.0, help="seconds before measuring")
    parser.add_argument("--hog", action="store_true", help="a process spinning on one core beside it")
    parser.add_argument("--only", type=int, choices=range(len(CONDITIONS)), help="run this condition only")
    args = parser.parse_args()
    if args.hog:
        hog = multiprocessing.Process(target=spin, daemon=True)
        hog.start()
    for name, page, clients in CONDITIONS if args.only is None else [CONDITIONS[args.only]]:
        r = measure(page, clients, args.duration, args.warmup)
        name += " + CPU hog" if args.hog else ""
        print(f"{name:<44} {r['rate_hz']:5.1f} Hz, jitter p50 {r['jitter_ms_p50']:5.1f} ms, "
              f"p99 {r['jitter_ms_p99']:6.1f} ms, overruns {r['overruns']} in {args.duration:g} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
