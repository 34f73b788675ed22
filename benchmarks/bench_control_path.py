"""The control path under load (tests/control_path.py): ``GET /api/state`` latency, REST
e-stop to acknowledgement and to telemetry, loop jitter, while the robot walks with
``--recordings`` recordings and ``--readers`` WebSocket + REST readers.

    python benchmarks/bench_control_path.py --speed max --recordings 10 --readers 30
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from control_path import measure, percentile  # noqa: E402
from live_server import LiveServer  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--speed", default="max", help="simulator speed factor or 'max'")
    parser.add_argument("--recordings", type=int, default=10)
    parser.add_argument("--readers", type=int, default=30)
    parser.add_argument("--duration", type=float, default=15.0, help="measured seconds")
    parser.add_argument("--estops", type=int, default=8)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as data, LiveServer(Path(data), "--speed", args.speed) as server:
        r = measure(server, args.recordings, args.readers, args.duration, args.estops)
    print(f"speed {args.speed}, {args.recordings} recordings, {args.readers} WebSocket + {args.readers} REST readers (5 Hz), "
          f"{args.duration:g} s")
    print(f"GET /api/state: p50 {r['state_ms_p50']:.1f} ms, p99 {r['state_ms_p99']:.1f} ms, "
          f"max {r['state_ms_max']:.1f} ms ({r['state_requests']} requests)")
    for name in ("estop_ack_ms", "estop_seen_ms"):
        v = r[name]
        print(f"{name}: p50 {percentile(v, 50):.1f}, max {max(v):.1f}  ({', '.join(f'{x:.0f}' for x in v)})")
    print(f"loop: {r['loop_updates']} updates ({r['loop_updates'] / args.duration:.0f}/s), "
          f"jitter p99 {r['loop_jitter_ms_p99']:.2f} ms, errors {r['loop_errors']}; "
          f"telemetry frames per reader min {r['frames_min']}; rows per recording min {r['rows_min']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
