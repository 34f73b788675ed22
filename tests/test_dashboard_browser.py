"""The dashboard reads everything from frames and loads the walk it missed (headless
Chromium through Playwright against a real ``hexapod-cpg serve``)."""

from __future__ import annotations

import math
import time

import pytest
from conftest import open_dashboard  # the browser fixture is there too
from live_server import LiveServer
from playwright.sync_api import expect

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with LiveServer(tmp_path_factory.mktemp("dashboard"), "--speed", "4") as s:
        yield s


def test_a_page_opened_mid_walk_shows_the_whole_path_since_reset(browser, server):
    with server.client() as api:
        api.post("/api/reset").raise_for_status()
        api.post("/api/start").raise_for_status()
        deadline = time.monotonic() + 30
        while api.get("/api/state").json()["odometry"]["distance_m"] < 0.3 and time.monotonic() < deadline:
            time.sleep(0.1)
        origin = api.get("/api/trajectory").json()["points"][0]
    page, problems = open_dashboard(browser, server)
    try:
        page.wait_for_function("window.dashboard.history.path.length > 20", timeout=5_000)
        # The path and the pose of one moment (one evaluate: no frame lands in between).
        path, here = page.evaluate("[window.dashboard.history.path, window.dashboard.frame.pose]")
        assert math.dist(path[0], origin) < 1e-3  # where the robot was reset, not where the page opened
        assert math.dist(path[-1], (here["x"], here["y"])) < 0.05
        problems.assert_none()
    finally:
        page.close()


def test_the_header_says_robot_time_and_it_stands_still_while_paused_or_estopped(browser, server):
    with server.client() as api:
        api.post("/api/reset").raise_for_status()
        api.post("/api/start").raise_for_status()
        deadline = time.monotonic() + 30
        while api.get("/api/state").json()["step"] < 20 and time.monotonic() < deadline:
            time.sleep(0.1)
        api.post("/api/pause").raise_for_status()
        paused = api.get("/api/state").json()
    page, problems = open_dashboard(browser, server)
    try:
        header = page.locator("#clock-t")
        moment = f"robot time {paused['t']:.1f} s · update {paused['step']}"
        expect(header).to_have_text(f"{moment} · paused")
        assert "standing still while paused or e-stopped" in header.get_attribute("title")
        with server.client() as api:
            api.post("/api/estop").raise_for_status()
            expect(header).to_have_text(f"{moment} · e-stop")
            frames = page.evaluate("window.dashboard.telemetry.framesReceived")
            page.wait_for_function(f"window.dashboard.telemetry.framesReceived > {frames + 10}")
            expect(header).to_have_text(f"{moment} · e-stop")  # e-stopped, the world does not step
            api.delete("/api/estop").raise_for_status()
        expect(header).to_have_text(f"{moment} · paused")
        problems.assert_none()
    finally:
        page.close()


def test_drive_network_and_loop_come_from_frames_without_polling_the_state(browser, server):
    page, problems = open_dashboard(browser, server)
    state_requests = []
    page.on("request", lambda r: "/api/state" in r.url and state_requests.append(r.url))
    try:
        with server.client() as api:
            api.put("/api/drive", json={"direction": "left"}).raise_for_status()
            api.put("/api/network", json={"cpgs": 6}).raise_for_status()
            api.post("/api/start").raise_for_status()
        expect(page.locator('.drive [data-direction="left"]')).to_have_attribute("aria-checked", "true", timeout=3_000)
        expect(page.locator('#network [data-cpgs="6"]')).to_have_attribute("aria-checked", "true", timeout=3_000)
        expect(page.locator("#clock-loop")).to_contain_text("Hz", timeout=3_000)
        time.sleep(1.5)
        assert state_requests == []
        problems.assert_none()
    finally:
        with server.client() as api:
            api.put("/api/drive", json={"direction": "forward"})
            api.put("/api/network", json={"cpgs": 3})
        page.close()


def test_the_cancel_button_stops_a_running_experiment(browser, server):
    with server.client() as api:
        job = api.post("/api/experiments", json={"name": "fig10", "trials": 50, "seed": 2}).json()["id"]
    page, problems = open_dashboard(browser, server)
    try:
        page.click("#tab-experiments")
        row = page.locator(f'#exp-list li[data-id="{job}"]')
        expect(row.locator(".meta")).to_contain_text("running", timeout=10_000)
        row.locator("button.cancel").click()
        expect(row.locator(".meta")).to_contain_text("cancelled", timeout=15_000)
        expect(row.locator("button.cancel")).to_be_hidden()
        with server.client() as api:
            assert api.get(f"/api/experiments/{job}").json()["status"] == "cancelled"
        problems.assert_none()
    finally:
        page.close()
