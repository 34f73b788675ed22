"""Recording storage under load (server/storage.py): a live server at 20 Hz with
``--recordings`` recordings sustained for ``--duration`` s; meanwhile the API is timed
(``GET /api/state``, ``GET /api/recordings``, ``GET /api/recordings/{id}``, a recording
started and stopped). Prints the latencies, rows written per second, rows dropped, and
that every recording's ``rows`` equals its stored CSV lines. Also the raw cost of 2,000
rows in one transaction against one transaction per row, on the same disk.

    python benchmarks/bench_storage.py --recordings 10 --duration 20
"""

from __future__ import annotations

import argparse
import sqlite3
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from control_path import percentile  # noqa: E402
from live_server import LiveServer  # noqa: E402


def transaction_cost(data_dir: Path, rows: int = 2000) -> tuple[float, float]:
    """ms for ``rows`` inserts: one transaction, then one transaction per row."""
    db = sqlite3.connect(data_dir / "tx.sqlite3", isolation_level=None)
    db.execute("PRAGMA journal_mode=WAL")
    db.execute("PRAGMA synchronous=FULL")
    db.execute("CREATE TABLE r (seq INTEGER, line TEXT)")
    line = "x" * 900  # about one recording row
    t0 = time.perf_counter()
    db.execute("BEGIN")
    db.executemany("INSERT INTO r VALUES (?, ?)", [(i, line) for i in range(rows)])
    db.execute("COMMIT")
    batched = (time.perf_counter() - t0) * 1e3
    t0 = time.perf_counter()
    db.executemany("INSERT INTO r VALUES (?, ?)", [(i, line) for i in range(rows)])
    single = (time.perf_counter() - t0) * 1e3
    db.close()
    return batched, single


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--recordings", type=int, default=10)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--speed", default="1", help="simulator speed (1 = 20 updates/s)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as data:
        batched, single = transaction_cost(Path(data))
        with LiveServer(Path(data), "--speed", args.speed) as server, server.client() as api:
            api.post("/api/start").raise_for_status()
            ids = [api.post("/api/recordings", json={"name": f"r{i}"}).json()["id"] for i in range(args.recordings)]
            timings: dict[str, list[float]] = {"state": [], "list": [], "one": [], "start+stop": []}
            t_end = time.monotonic() + args.duration
            k = 0
            while time.monotonic() < t_end:
                for name, call in (("state", lambda: api.get("/api/state")),
                                   ("list", lambda: api.get("/api/recordings")),
                                   ("one", lambda: api.get(f"/api/recordings/{ids[k % len(ids)]}"))):
                    t0 = time.perf_counter()
                    call().raise_for_status()
                    timings[name].append((time.perf_counter() - t0) * 1e3)
                if k % 20 == 0:
                    t0 = time.perf_counter()
                    extra = api.post("/api/recordings", json={"name": "extra"}).json()["id"]
                    api.delete(f"/api/recordings/{extra}").raise_for_status()
                    timings["start+stop"].append((time.perf_counter() - t0) * 1e3)
                k += 1
                time.sleep(0.02)
            infos = [api.delete(f"/api/recordings/{i}").json() for i in ids]
            consistent = all(len(api.get(r["csv_url"]).text.splitlines()) == r["rows"] + 1 for r in infos)
    every = [v for values in timings.values() for v in values]
    rows = sum(r["rows"] for r in infos)
    print(f"{args.recordings} recordings at {20 * float(args.speed):g} updates/s for {args.duration:g} s: "
          f"{rows} rows ({rows / args.duration:.0f}/s), dropped {sum(r['dropped'] for r in infos)}, "
          f"rows == stored CSV lines: {consistent}")
    for name, values in timings.items():
        print(f"  {name:>10}: p50 {percentile(values, 50):6.1f} ms, p99 {percentile(values, 99):6.1f} ms, "
              f"max {max(values):6.1f} ms ({len(values)})")
    print(f"API p99 over all {len(every)} requests: {percentile(every, 99):.1f} ms (goal < 50 ms)")
    print(f"2,000 rows: one transaction {batched:.0f} ms, one transaction per row {single:.0f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
