"""``hexapod-cpg serve --solver-iterations N --joint-solver-iterations M``: the live simulator
runs the constraint solver it is given (docs/simulation.md, "Solver convergence")."""

from __future__ import annotations

import subprocess
import sys

from live_server import REPO, LiveServer, wait_for


def test_the_live_simulator_runs_the_solver_it_is_given(tmp_path):
    with LiveServer(tmp_path, "--solver-iterations", "200", "--joint-solver-iterations", "4") as server, \
            server.client() as api:
        assert api.get("/api/config").json()["solver"] == {"iterations": 200, "joint_iterations": 4}
        assert api.post("/api/start").status_code == 200
        first = api.get("/api/state").json()["step"]
        state = wait_for(lambda: api.get("/api/state").json(), lambda s: s["step"] >= first + 20, 20.0)
        assert state["step"] >= first + 20 and state["running"] and state["loop"]["errors"] == 0


def test_a_bad_solver_setting_is_refused_naming_it(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "server.cli", "serve", "--no-viser", "--data-dir", str(tmp_path), "--solver-iterations", "0"],
        cwd=REPO, capture_output=True, text=True, timeout=60,
    )
    assert out.returncode == 2 and "solver_iterations" in out.stderr
