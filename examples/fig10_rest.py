"""Reproduce the Fig. 10 protocol of Ren et al. (IROS 2012) through the REST API only.

amosii.md §9: the CTr joints of LM, RF and RH fixed (the legs support but cannot lift);
the master (front) and hind CPGs at period 8; the middle CPG at 4, 5, 6 and 8
(synchronized). For each, the robot walks from the origin until it has advanced
``--distance`` along its heading at reset, and the lateral deviation there is printed
(positive = left; at exactly 2 m the server's own crossing measure). Standard library only.

    hexapod-cpg serve --speed max &
    python examples/fig10_rest.py --distance 2.0
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import urllib.error
import urllib.request

DAMAGED_LEGS = ("LM", "RF", "RH")
MIDDLE_PERIODS = (4, 5, 6, 8)


class Api:
    def __init__(self, url: str, token: str | None):
        self.url = url.rstrip("/")
        self.headers = {"Content-Type": "application/json"}
        if token:
            self.headers["Authorization"] = f"Bearer {token}"

    def call(self, method: str, path: str, body: dict | None = None) -> dict:
        data = None if body is None else json.dumps(body).encode()
        request = urllib.request.Request(self.url + path, data=data, method=method, headers=self.headers)
        try:
            with urllib.request.urlopen(request, timeout=10) as response:
                return json.load(response)
        except urllib.error.HTTPError as e:
            sys.exit(f"{method} {path} -> {e.code}: {e.read().decode()}")


def walk(api: Api, middle_period: int, distance_m: float, max_time_s: float) -> dict:
    """One run of the protocol; returns the odometry where it ended."""
    api.call("POST", "/api/pause")
    api.call("PUT", "/api/network", {"cpgs": 3})
    api.call("POST", "/api/gait", {"gait": "fast_wave"})  # every CPG at 8, synchronized
    if middle_period != 8:
        api.call("PATCH", "/api/cpgs/1", {"period": middle_period, "synchronized": False})
    for leg in DAMAGED_LEGS:
        api.call("PUT", f"/api/legs/{leg}/damage", {"mode": "ctr_locked"})
    api.call("POST", "/api/reset")
    api.call("POST", "/api/start")
    while True:
        state = api.call("GET", "/api/state")
        odometry = state["odometry"]
        if odometry is None:
            sys.exit(f"the {state['backend']} backend measures no pose: Fig. 10 needs the simulator")
        if odometry["distance_m"] >= distance_m or odometry["fallen"] or state["t"] >= max_time_s:
            break
        time.sleep(0.05)
    api.call("POST", "/api/pause")
    # The server measures the deviation exactly where the path crossed 2 m (the paper's
    # measure); for other distances, where the robot was when we looked.
    at = odometry["deviation_at_target_m"]
    return {"t": state["t"], **odometry, "lateral_deviation_m": odometry["lateral_deviation_m"] if at is None else at}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--url", default="http://127.0.0.1:8000")
    parser.add_argument("--token", default=os.environ.get("HEXAPOD_TOKEN"))
    parser.add_argument("--distance", type=float, default=2.0, help="walk until this far along the heading, m")
    parser.add_argument("--max-time", type=float, default=600.0, help="give up after this much robot time, s")
    args = parser.parse_args(argv)
    api = Api(args.url, args.token)
    print("middle period  distance_m  lateral_deviation_m  heading_change_deg  robot_time_s")
    for period in MIDDLE_PERIODS:
        r = walk(api, period, args.distance, args.max_time)
        label = f"{period}{' (sync)' if period == 8 else ''}"
        print(f"{label:>13}  {r['distance_m']:10.3f}  {r['lateral_deviation_m']:19.3f}  "
              f"{r['heading_change_deg']:18.1f}  {r['t']:12.1f}", flush=True)
    for leg in DAMAGED_LEGS:
        api.call("DELETE", f"/api/legs/{leg}/damage")
    return 0


if __name__ == "__main__":
    sys.exit(main())
