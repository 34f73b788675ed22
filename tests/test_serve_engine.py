"""``hexapod-cpg serve --engine mujoco --physics-dt S``: the live simulator runs the engine and
numerics it is given, says so in /api/config and the dashboard's header, and walks
(docs/simulation.md, "The two engines")."""

from __future__ import annotations

import subprocess
import sys

import pytest
from live_server import REPO, LiveServer, wait_for


def test_the_live_simulator_runs_the_engine_it_is_given(tmp_path, browser):
    with LiveServer(tmp_path, "--engine", "mujoco", "--physics-dt", "0.001") as server, server.client() as api:
        sim = api.get("/api/config").json()["sim"]
        assert sim["engine"] == "mujoco" and sim["physics_dt_s"] == pytest.approx(0.001)
        assert api.post("/api/start").status_code == 200
        first = api.get("/api/state").json()
        state = wait_for(lambda: api.get("/api/state").json(), lambda s: s["step"] >= first["step"] + 40, 30.0)
        assert state["running"] and state["loop"]["errors"] == 0
        assert state["pose"]["x"] > first["pose"]["x"], "the MuJoCo robot walks forward"
        page = browser.new_page()
        page.goto(server.url)
        page.wait_for_function("document.querySelector('#connection .label').textContent.includes('mujoco')")
        page.close()


def test_the_default_engine_is_pybullet_at_its_converged_numerics(tmp_path):
    with LiveServer(tmp_path) as server, server.client() as api:
        from server.backends.sim_pybullet import PyBulletRobot

        assert api.get("/api/config").json()["sim"] == {
            "engine": "pybullet", "physics_dt_s": PyBulletRobot.DEFAULT_PHYSICS_DT_S,
            "solver_iterations": PyBulletRobot.DEFAULT_SOLVER_ITERATIONS}


@pytest.mark.parametrize("args,field", [(("--engine", "ode"), "engine"), (("--physics-dt", "0.03"), "physics_dt_s"),
                                        (("--solver-iterations", "0"), "solver_iterations")])
def test_a_bad_engine_or_numerics_is_refused_naming_it(tmp_path, args, field):
    out = subprocess.run(
        [sys.executable, "-m", "server.cli", "serve", "--no-viser", "--data-dir", str(tmp_path), *args],
        cwd=REPO, capture_output=True, text=True, timeout=60,
    )
    assert out.returncode == 2 and field in out.stderr, out.stderr
