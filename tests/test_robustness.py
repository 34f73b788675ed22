"""``hexapod-cpg experiment robustness``: the sweep's points, a tiny sweep end to end on
both engines' trial machinery, and the same sweep as Ray tasks on a real local cluster
(``ray start --head``, a separate process, not Ray inside the test)."""

from __future__ import annotations

import json
import math
import os
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile

import numpy as np
import pytest

from server.experiments.robustness import CLAIMS, CONDITIONS, RANGES, run_robustness, sweep_points

#: Walks so short that the claims mean nothing: the machinery is under test here.
TINY = {"distance_m": 0.05, "max_time_s": 6.0, "settle_s": 0.5, "warmup_updates": 300}


def test_points_cover_each_range_alone_and_together():
    points = sweep_points("mujoco", levels=3, samples=8, seed=1)
    assert points[0].kind == "base" and points[0].physics == ()
    alone = [p for p in points if p.kind == "one at a time"]
    assert len(alone) == 3 * len(RANGES)
    for name, (lo, hi) in RANGES.items():
        values = sorted(v for p in alone for k, v in p.physics if k == name)
        assert values == pytest.approx([lo, (lo + hi) / 2, hi])
    cube = np.array([[v for _, v in p.physics] for p in points if p.kind == "hypercube"])
    assert cube.shape == (8, len(RANGES))
    for j, (lo, hi) in enumerate(RANGES.values()):
        strata = np.floor((cube[:, j] - lo) / (hi - lo) * 8).astype(int)
        assert sorted(strata) == list(range(8)), "one sample in each eighth of every range"
    # PyBullet does not model backlash: it is left at the base value there.
    assert all("servo.backlash_rad" not in dict(p.physics) for p in sweep_points("pybullet", 2, 4))
    for bad, field in (({"levels": 1}, "levels"), ({"samples": -1}, "samples"), ({"parameters": ("mass",)}, "parameters")):
        with pytest.raises(ValueError, match=field):
            sweep_points("mujoco", **{"levels": 2, "samples": 0, **bad})


def test_a_tiny_sweep_reports_every_claim(tmp_path):
    result = run_robustness("mujoco", trials=1, levels=2, samples=1, overrides=TINY, workers=2, out_dir=tmp_path)
    n_points = 1 + 2 * len(RANGES) + 1
    assert len(result["points"]) == n_points and len(result["trials"]) == n_points * len(CONDITIONS)
    assert set(result["fractions"]) == set(CLAIMS)
    for fractions in result["fractions"].values():
        assert all(0.0 <= f <= 1.0 for f in fractions.values())
    backlash = [p for p in result["points"] if "servo.backlash_rad" in p["physics"] and p["kind"] != "hypercube"]
    assert [p["physics"]["servo.backlash_rad"] for p in backlash] == pytest.approx([0.0, math.radians(1.0)])
    for name in ("robustness_trials.csv", "robustness_table.md", "robustness_result.json"):
        assert (tmp_path / name).stat().st_size > 0
    assert (tmp_path / "robustness.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    saved = json.loads((tmp_path / "robustness_result.json").read_text())
    assert saved["fractions"] == result["fractions"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def ray_cluster():
    """A real Ray head node in its own processes, as `ray start --head` makes on a cluster,
    with token authentication as Ray requires; (address, environment of its clients).
    Ray resolves a loopback address to this machine's own interface: nothing leaves it."""
    ray_cli = shutil.which("ray") or pytest.fail("the ray command is missing: pip install -e '.[test]'")
    port = _free_port()
    env = {**os.environ, "RAY_AUTH_TOKEN": secrets.token_hex(16)}
    temp_dir = tempfile.mkdtemp(prefix="ray-")  # short: Ray's socket paths must fit 107 bytes
    started = subprocess.run(
        [ray_cli, "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}", "--num-cpus=2",
         "--include-dashboard=false", f"--temp-dir={temp_dir}", "--disable-usage-stats"],
        capture_output=True, text=True, timeout=120, env=env)
    assert started.returncode == 0, started.stderr[-2000:]
    try:
        yield f"127.0.0.1:{port}", env
    finally:
        subprocess.run([ray_cli, "stop", "--force"], capture_output=True, timeout=120, env=env)
        shutil.rmtree(temp_dir, ignore_errors=True)


@pytest.mark.slow
def test_the_sweep_runs_as_ray_tasks_on_a_cluster(ray_cluster, tmp_path):
    address, env = ray_cluster
    code = subprocess.run(
        [sys.executable, "-m", "server.cli", "experiment", "robustness", "--engine", "mujoco", "--trials", "1",
         "--parameters", "contact.friction", "--levels", "2", "--samples", "0", "--distance", "0.05",
         "--max-time", "6", "--ray", address,
         "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=900, env=env,
    )
    assert code.returncode == 0, code.stderr[-2000:]
    saved = json.loads((tmp_path / "robustness_result.json").read_text())
    assert [p["physics"] for p in saved["points"]] == [{}, {"contact.friction": 0.6}, {"contact.friction": 1.5}]
    assert "| claim |" in code.stdout
