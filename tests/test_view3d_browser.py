"""The embedded 3D view in a real browser: the robot, not viser's chrome (docs/api.md,
"3D view"). Headless Chromium here renders WebGL in software (SwiftShader), which is
what makes viser show its notice."""

from __future__ import annotations

import time

import httpx
import pytest
from conftest import open_dashboard, screenshots  # the browser fixture is there too
from live_server import LiveServer, wait_for
from playwright.sync_api import expect

pytestmark = pytest.mark.browser



@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with LiveServer(tmp_path_factory.mktemp("view3d"), viser=True) as s:
        httpx.post(s.url + "/api/start", timeout=5).raise_for_status()
        yield s


def follow(server: LiveServer) -> bool:
    return httpx.get(server.url + "/api/view3d", timeout=5).json()["follow"]


def test_the_embedded_view_shows_the_robot_and_the_dashboard_words_its_notices(browser, server):
    page, problems = open_dashboard(browser, server, view3d=True)
    viewer = page.frame_locator("#viser")
    expect(viewer.locator("canvas").first).to_be_visible(timeout=20_000)
    expect(viewer.get_by_text("Connected")).to_be_visible(timeout=20_000)
    time.sleep(2)  # viser's notice would be up by now
    # viser's own notice is withdrawn, its GUI holds nothing (the follow switch is the page's) ...
    expect(viewer.get_by_text("Software WebGL rendering detected")).to_have_count(0)
    expect(viewer.get_by_text("Camera follows")).to_have_count(0)
    # ... and the dashboard says it in its own words, once per browser.
    expect(page.locator(".toast")).to_contain_text("without a GPU")
    page.reload()
    page.wait_for_function("window.dashboard && window.dashboard.telemetry.framesReceived > 5", timeout=10_000)
    expect(viewer.locator("canvas").first).to_be_visible(timeout=20_000)
    time.sleep(1)
    expect(page.locator(".toast", has_text="without a GPU")).to_have_count(0)
    # The follow switch in the panel header is the server's setting.
    switch = page.get_by_role("button", name="Camera follows")
    expect(switch).to_have_attribute("aria-pressed", "true")
    switch.click()
    expect(switch).to_have_attribute("aria-pressed", "false")
    assert wait_for(lambda: follow(server), lambda f: f is False, 15) is False
    switch.click()
    expect(switch).to_have_attribute("aria-pressed", "true")
    assert wait_for(lambda: follow(server), lambda f: f is True, 15) is True
    page.wait_for_function("window.dashboard.frame.odometry.distance_m > 0.1", timeout=30_000)
    page.mouse.move(0, 0)
    time.sleep(6)  # the reloaded viewer fades its scene in (slowly on a busy machine)
    page.locator(".view3d").screenshot(path=str(screenshots() / "view3d.png"))
    problems.assert_none()
    page.close()


def test_the_switched_off_view_is_a_short_note(browser, server):
    page, problems = open_dashboard(browser, server)
    expect(page.locator("#viser-missing")).to_have_text("3D view off.")
    expect(page.get_by_role("button", name="Camera follows")).to_be_hidden()
    assert page.locator(".view3d").bounding_box()["height"] < 120
    problems.assert_none()
    page.close()


def test_closing_a_3d_tab_while_the_camera_follows_warns_nothing(browser, server):
    for _ in range(3):
        page = browser.new_page()
        page.goto(f"http://localhost:{server.viser_port}/")
        expect(page.locator("canvas").first).to_be_visible(timeout=20_000)
        time.sleep(1)
        page.close()
    time.sleep(1.5)
    assert "closed connection" not in server.output()


def view_state(server: LiveServer) -> dict:
    return httpx.get(server.url + "/api/view3d", timeout=5).json()


def test_a_replay_shows_its_robot_in_the_3d_view(browser, server):
    with server.client() as api:
        api.post("/api/reset").raise_for_status()  # the replayed walk starts where the live one has left
        rec = api.post("/api/recordings", json={"name": "for the 3D view"}).json()
        wait_for(lambda: api.get(f"/api/recordings/{rec['id']}").json()["rows"], lambda n: n > 60, 30, 0.2)
        api.delete(f"/api/recordings/{rec['id']}").raise_for_status()
    page, problems = open_dashboard(browser, server, view3d=True)
    expect(page.frame_locator("#viser").locator("canvas").first).to_be_visible(timeout=20_000)
    page.get_by_role("tab", name="Experiments").click()
    page.get_by_role("button", name="Replay for the 3D view").click()
    assert wait_for(lambda: view_state(server)["replay"], lambda r: r == {"recording": rec["id"], "row": 0}, 15)
    page.wait_for_function("window.dashboard.liveFrame.odometry.distance_m > 0.4", timeout=30_000)
    page.locator("#replay-scrub").fill("50")
    assert wait_for(lambda: view_state(server)["replay"], lambda r: r and r["row"] == 50, 15)["row"] == 50
    page.mouse.move(0, 0)
    time.sleep(6)  # the viewer, hidden on the Experiments tab, catches up with the scene
    page.locator(".view3d").screenshot(path=str(screenshots() / "replay3d.png"))
    page.get_by_role("button", name="Back to live").click()
    assert wait_for(lambda: view_state(server)["replay"], lambda r: r is None, 15) is None
    problems.assert_none()
    page.close()
