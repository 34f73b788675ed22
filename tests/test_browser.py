"""The dashboard in a real browser (web/README.md): Debian's headless Chromium driven by
Playwright against a real ``hexapod-cpg serve`` (uvicorn, PyBullet, viser) on loopback.

Every page records console errors, uncaught exceptions, failed responses and every request
whose host is not loopback; each test ends by asserting there were none.
"""

from __future__ import annotations

import json
import os
import re
import time
from pathlib import Path

import httpx
import pytest
from conftest import open_dashboard  # the browser fixture is there too
from live_server import REPO, LiveServer
from playwright.sync_api import Page, expect

pytestmark = pytest.mark.browser

ARTIFACTS = Path(os.environ.get("HEXAPOD_ARTIFACTS", REPO / "artifacts"))


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with LiveServer(tmp_path_factory.mktemp("browser"), viser=True) as s:
        yield s


def api_state(server: LiveServer) -> dict:
    return httpx.get(server.url + "/api/state", timeout=5).json()


def wait_for(predicate, timeout_s: float = 10.0, interval_s: float = 0.1):
    """Poll until ``predicate()`` is truthy; return its value (or fail with the last one)."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value or time.monotonic() > deadline:
            assert value, "condition not met in time"
            return value
        time.sleep(interval_s)


def plotted(page: Page, plot: str, series: int) -> dict[int, float]:
    """One series as a live plot holds it: {controller update: value}."""
    data = page.evaluate(f"(() => {{ const d = window.dashboard.plots.{plot}.plot.data;"
                         f" return [Array.from(d[0]), Array.from(d[{series + 1}])]; }})()")
    return {int(s): v for s, v in zip(*data) if v is not None}


def plotted_x1(page: Page, cpg_index: int) -> dict[int, float]:
    """x₁ of one CPG in the Fig. 7 plot."""
    return plotted(page, "cpgPlot", cpg_index)


def periodic_with(samples: dict[int, float], period: int, last_n: int = 40, tol: float = 1e-3) -> bool:
    """True when the last ``last_n`` plotted updates repeat after ``period`` updates."""
    steps = sorted(samples)[-last_n:]
    pairs = [(samples[s], samples[s - period]) for s in steps if s - period in samples]
    return len(pairs) >= last_n // 2 and all(abs(a - b) < tol for a, b in pairs)


@pytest.fixture()
def fresh(server):
    """Every test starts from the same live settings: 3 CPGs, tripod, healthy, forward, running."""
    with server.client() as api:
        api.delete("/api/estop").raise_for_status()
        api.put("/api/network", json={"cpgs": 3}).raise_for_status()
        api.post("/api/gait", json={"gait": "tripod"}).raise_for_status()
        api.put("/api/drive", json={"direction": "forward"}).raise_for_status()
        for leg in ("RF", "RM", "RH", "LF", "LM", "LH"):
            api.delete(f"/api/legs/{leg}/damage").raise_for_status()
        api.post("/api/reset").raise_for_status()
        api.post("/api/start").raise_for_status()
    return server


def test_page_loads_offline_without_errors(browser, fresh):
    page, problems = open_dashboard(browser, fresh, view3d=True)
    # The 3D view is the viser page on its own loopback port, and it connects.
    # From the other loopback name: its own renderer process (web/js/main.js view3dUrl).
    expect(page.locator("#viser")).to_have_attribute("src", f"http://localhost:{fresh.viser_port}/", timeout=10_000)
    expect(page.frame_locator("#viser").locator("canvas").first).to_be_visible(timeout=20_000)
    # Every panel is there and labelled.
    for heading in ("CPGs", "Legs", "3D robot", "CPG output x₁", "Motor neurons", "Trajectory, top view", "Gait diagram"):
        expect(page.get_by_role("heading", name=heading)).to_be_visible()
    expect(page.locator("#cpg-list .cpg")).to_have_count(3)
    expect(page.get_by_role("button", name="STOP")).to_be_visible()
    # Every control has a name a screen reader (and a test) can find it by.
    unnamed = page.evaluate("""() => [...document.querySelectorAll('button, select, input, textarea, [role=button]')]
        .filter((el) => !el.closest('[hidden]'))
        .filter((el) => !(el.getAttribute('aria-label') || el.labels?.length || el.textContent.trim()))
        .map((el) => el.outerHTML.slice(0, 80))""")
    assert unnamed == []
    time.sleep(3)  # let the viser client finish loading its assets
    # The switch turns the 3D view off and on again.
    switch = page.get_by_role("button", name="3D view")
    switch.click()
    expect(switch).to_have_attribute("aria-pressed", "false")
    expect(page.locator("#viser")).to_be_hidden()
    switch.click()
    expect(page.locator("#viser")).to_be_visible()
    problems.assert_none()
    page.close()


def test_clicking_a_leg_and_a_damage_mode_changes_the_server_state(browser, fresh):
    page, problems = open_dashboard(browser, fresh)
    page.locator('#legs-svg [data-leg="RH"]').click()
    expect(page.locator("#leg-selected")).to_contain_text("RH")
    page.get_by_role("button", name="CTr locked").click()
    wait_for(lambda: api_state(fresh)["legs"]["RH"]["damage"] == "ctr_locked", 5)
    # The top view marks it from the telemetry.
    expect(page.locator('#legs-svg [data-leg="RH"]')).to_have_attribute("data-damage", "ctr_locked")
    # Keyboard: Tab reaches the legs; Enter selects one, then "Lifted".
    page.locator("body").focus()
    for _ in range(80):
        page.keyboard.press("Tab")
        if page.evaluate("document.activeElement.dataset.leg") == "LF":
            break
    else:
        pytest.fail("Tab never reached leg LF")
    page.keyboard.press("Enter")
    expect(page.locator("#leg-selected")).to_contain_text("LF")
    page.get_by_role("button", name="Lifted").focus()
    page.keyboard.press("Enter")
    wait_for(lambda: api_state(fresh)["legs"]["LF"]["damage"] == "lifted", 5)
    # Repair.
    page.get_by_role("button", name="Healthy (repair)").click()
    wait_for(lambda: api_state(fresh)["legs"]["LF"]["damage"] is None, 5)
    assert api_state(fresh)["legs"]["RH"]["damage"] == "ctr_locked"
    expect(page.locator('#legs-svg [data-leg="LF"]')).to_have_attribute("data-damage", "")
    problems.assert_none()
    page.close()


def test_changing_a_period_shows_up_in_the_plotted_signal(browser, fresh):
    """Fig. 7 plot: the master's x₁ settles on a period-6 orbit, then on period 8 after the
    change in the page (amosii.md §1: P = 6 and 8 converge within a few hundred updates)."""
    with fresh.client() as api:
        api.put("/api/network", json={"cpgs": 1}).raise_for_status()
    page, problems = open_dashboard(browser, fresh)
    select = page.get_by_label("Period of CPG1")
    select.select_option("6")
    wait_for(lambda: periodic_with(plotted_x1(page, 0), 6), 30, 0.5)
    assert not periodic_with(plotted_x1(page, 0), 8)

    chosen = time.monotonic()
    select.select_option("8")
    # The new period reaches the page's frames within a second ...
    page.wait_for_function("window.dashboard.frame.cpgs[0].period === 8", timeout=1_000)
    latency_s = time.monotonic() - chosen
    # ... and the plotted signal follows: periodic with 8, no longer with 6.
    wait_for(lambda: periodic_with(plotted_x1(page, 0), 8), 30, 0.5)
    assert not periodic_with(plotted_x1(page, 0), 6)
    assert api_state(fresh)["cpgs"][0]["period"] == 8
    print(f"period change reached the page after {latency_s * 1000:.0f} ms")
    problems.assert_none()
    page.close()


def test_motor_plot_shows_the_chosen_leg_and_the_gait_cycle(browser, fresh):
    """Fig. 9 plot: the TC, CTr, FTi commands of the chosen leg; at the tetrapod (P = 5) they
    repeat every T = P(2P+1) = 55 updates (amosii.md §2), not every 36 (the tripod's T)."""
    page, problems = open_dashboard(browser, fresh)
    page.get_by_role("button", name="tetrapod (5)").click()
    page.get_by_label("Leg of the motor-neuron plot").select_option("LH")
    expect(page.locator("#plot-motor .u-legend")).to_contain_text("CTr (LH)")
    ctr = lambda: plotted(page, "motorPlot", 1)  # noqa: E731 - series 1 = CTr
    wait_for(lambda: periodic_with(ctr(), 55, last_n=120), 60, 1.0)
    assert not periodic_with(ctr(), 36, last_n=120)
    # The plotted values are LH's commands (motor CL2, index 11) as the frames carried them.
    # Both read in one go, so no frame lands in between.
    steps, carried, plot_steps, shown = page.evaluate("""() => {
        const h = window.dashboard.history, d = window.dashboard.plots.motorPlot.plot.data;
        return [h.step, h.motors.map((m) => m[11]), Array.from(d[0]), Array.from(d[2])]; }""")
    carried = dict(zip(steps, carried))
    shown = dict(zip(plot_steps, shown))
    assert len(shown) > 100 and all(carried[s] == v for s, v in shown.items())
    problems.assert_none()
    page.close()


def test_two_pages_stay_in_sync(browser, fresh):
    a, problems_a = open_dashboard(browser, fresh)
    b, problems_b = open_dashboard(browser, fresh)
    # Regroup to 6 CPGs in page A: page B shows six CPG cards and the 6 selected.
    a.locator('#network [data-cpgs="6"]').click()
    expect(b.locator("#cpg-list .cpg")).to_have_count(6, timeout=3_000)
    expect(b.locator('#network [data-cpgs="6"]')).to_have_attribute("aria-checked", "true")
    # M-neuron of CPG2 off in A: B shows it desynchronized with its own period selectable.
    a.locator('#cpg-list .cpg[data-cpg="1"] [data-role="sync"]').click()
    expect(b.locator('#cpg-list .cpg[data-cpg="1"] [data-role="sync"]')).to_have_attribute("aria-pressed", "false", timeout=3_000)
    expect(b.get_by_label("Period of CPG2")).to_be_enabled()
    # A period in B shows in A.
    b.get_by_label("Period of CPG2").select_option("5")
    expect(a.get_by_label("Period of CPG2")).to_have_value("5", timeout=3_000)
    # Drive direction in B shows in A.
    b.get_by_role("radio", name="left").click()
    expect(a.get_by_role("radio", name="left")).to_have_attribute("aria-checked", "true", timeout=3_000)
    state = api_state(fresh)
    assert state["network"] == 6 and state["drive"] == "left"
    assert state["cpgs"][1]["synchronized"] is False and state["cpgs"][1]["period"] == 5
    # The e-stop from A's keyboard shows in B; B clears it, A sees that.
    a.keyboard.press("Space")
    expect(b.locator("#estop-banner")).to_be_visible(timeout=3_000)
    b.get_by_role("button", name="Clear e-stop").click()
    expect(a.locator("#estop-banner")).to_be_hidden(timeout=3_000)
    # A gait preset in A resynchronizes everything in B.
    a.get_by_role("button", name="tetrapod (5)").click()
    expect(b.locator('#cpg-list .cpg[data-cpg="1"] [data-role="sync"]')).to_have_attribute("aria-pressed", "true", timeout=3_000)
    expect(b.get_by_label("Period of CPG1")).to_have_value("5")
    problems_a.assert_none()
    problems_b.assert_none()
    a.close()
    b.close()


def test_space_is_the_estop_and_it_holds_until_cleared(browser, fresh):
    page, problems = open_dashboard(browser, fresh)
    # Even with a button focused, Space stops (and does not press that button).
    page.get_by_role("button", name="↺ Reset").focus()
    step_before = api_state(fresh)["step"]
    page.keyboard.press("Space")
    wait_for(lambda: api_state(fresh)["estop"], 3)
    expect(page.locator("#estop-banner")).to_be_visible()
    # Motion stopped: the controller no longer updates and the commands the page shows hold.
    held = page.evaluate("window.dashboard.frame")
    time.sleep(0.5)
    now = page.evaluate("window.dashboard.frame")
    assert now["step"] == held["step"] and now["motors"] == held["motors"]
    assert now["step"] >= step_before, "Space also pressed Reset"
    page.get_by_role("button", name="Clear e-stop").click()
    wait_for(lambda: not api_state(fresh)["estop"], 3)
    expect(page.locator("#estop-banner")).to_be_hidden()
    # Escape stops too.
    page.keyboard.press("Escape")
    wait_for(lambda: api_state(fresh)["estop"], 3)
    page.get_by_role("button", name="Clear e-stop").click()
    wait_for(lambda: not api_state(fresh)["estop"], 3)
    problems.assert_none()
    page.close()


def test_bad_input_is_reported_not_crashing(browser, fresh):
    """A refused change (a custom experiment with malformed JSON, a server 4xx) shows a
    message naming the problem; the page keeps working."""
    page, problems = open_dashboard(browser, fresh)
    page.get_by_role("tab", name="Experiments").click()
    page.get_by_label("Experiment", exact=True).select_option("custom")
    page.get_by_label("Settings (JSON)").fill('{"n_cpgs": 3, "periods": [4, 4]}')
    page.get_by_role("button", name="Run in the background").click()
    expect(page.locator(".toast.error")).to_contain_text("periods", timeout=5_000)
    page.get_by_label("Settings (JSON)").fill("{not json")
    page.get_by_role("button", name="Run in the background").click()
    expect(page.locator(".toast.error").last).to_contain_text("not valid JSON")
    # The one refusal this test asked for, reported by the browser as a failed load.
    assert problems.failed_responses == [f"422 {fresh.url}/api/experiments"]
    assert problems.console_errors == ["Failed to load resource: the server responded with a status of 422 (Unprocessable Entity)"]
    problems.failed_responses, problems.console_errors = [], []
    # The page still works: a leg can be broken.
    page.get_by_role("tab", name="Live").click()
    page.locator('#legs-svg [data-leg="LM"]').click()
    page.get_by_role("button", name="Unpowered").click()
    wait_for(lambda: api_state(fresh)["legs"]["LM"]["damage"] == "unpowered", 5)
    problems.assert_none()
    page.close()


def test_experiment_runs_in_the_background_with_progress_and_result(browser, fresh):
    page, problems = open_dashboard(browser, fresh)
    page.get_by_role("tab", name="Experiments").click()
    page.get_by_label("Experiment", exact=True).select_option("custom")
    # The form is prefilled with the live settings; shorten the walk for the test.
    expect(page.get_by_label("Settings (JSON)")).to_have_value(re.compile(r'"n_cpgs"'))
    settings = json.loads(page.get_by_label("Settings (JSON)").input_value())
    assert settings["n_cpgs"] == 3 and settings["periods"] == [4, 4, 4]
    settings.update(distance_m=0.05, max_time_s=20, warmup_updates=100, settle_s=0.5)
    page.get_by_label("Settings (JSON)").fill(json.dumps(settings))
    page.get_by_label("Trials per condition").fill("2")
    page.get_by_role("button", name="Run in the background").click()
    item = page.locator("#exp-list li.current")
    expect(item).to_contain_text("custom · 2 trials")
    expect(item.locator(".meta")).to_contain_text("done", timeout=120_000)
    expect(item.locator("progress")).to_have_attribute("value", "100")
    result = page.locator("#exp-result")
    expect(result.locator("canvas")).to_have_count(2)
    expect(result.locator("table")).to_contain_text("custom")
    job = httpx.get(fresh.url + "/api/experiments", timeout=5).json()[0]
    assert job["status"] == "done" and len(job["result"]["trials"]) == 2
    # The live robot kept walking meanwhile.
    assert api_state(fresh)["running"]
    problems.assert_none()
    page.close()


def test_recording_started_stopped_and_downloaded_as_csv(browser, fresh):
    page, problems = open_dashboard(browser, fresh)
    page.get_by_role("tab", name="Experiments").click()
    page.get_by_role("button", name="● Start recording").click()
    expect(page.get_by_role("button", name="■ Stop")).to_be_enabled(timeout=5_000)
    time.sleep(1.5)
    page.get_by_role("button", name="■ Stop").click()
    expect(page.get_by_role("button", name="● Start recording")).to_be_enabled(timeout=5_000)
    link = page.locator("#rec-list li a").first
    with page.expect_download() as download_info:
        link.click()
    csv_text = Path(download_info.value.path()).read_text()
    header, *rows = csv_text.strip().splitlines()
    columns = header.split(",")
    assert {"t_s", "step", "u_TR0", "x_m"} <= set(columns)
    assert len(rows) >= 10, "1.5 s at 20 Hz should record about 30 rows"
    steps = [int(r.split(",")[columns.index("step")]) for r in rows]
    assert steps == sorted(steps)
    problems.assert_none()
    page.close()


def test_reconnects_by_itself_after_a_server_restart(browser, tmp_path):
    with LiveServer(tmp_path) as server:
        page, problems = open_dashboard(browser, server)
        server.stop()
        expect(page.locator("#connection")).to_have_attribute("data-state", "disconnected", timeout=10_000)
        expect(page.locator("#connection")).to_contain_text("reconnecting")
        server.start()  # same port, same data directory
        expect(page.locator("#connection")).to_have_attribute("data-state", "connected", timeout=15_000)
        before = page.evaluate("window.dashboard.telemetry.framesReceived")
        page.wait_for_function(f"window.dashboard.telemetry.framesReceived > {before + 5}", timeout=10_000)
        # Only the reconnect's own failures (the WebSocket and config fetches while down).
        problems.console_errors = [e for e in problems.console_errors if "WebSocket" not in e and "ERR_CONNECTION_REFUSED" not in e]
        problems.assert_none()
        page.close()


def test_screenshot_of_the_dashboard_walking(browser, fresh):
    with fresh.client() as api:
        api.put("/api/legs/RF/damage", json={"mode": "ctr_locked"}).raise_for_status()
    page, problems = open_dashboard(browser, fresh, view3d=True)
    page.locator('#legs-svg [data-leg="RF"]').click()
    # Walking as the page shows it: a few gait cycles and some distance since the reset.
    page.wait_for_function("window.dashboard.frame.odometry.distance_m > 0.15 && window.dashboard.history.step.length > 200",
                           timeout=40_000)
    frame = page.evaluate("window.dashboard.frame")
    assert frame["running"] and frame["legs"]["RF"] == "ctr_locked"
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    shot = ARTIFACTS / "dashboard-walking.png"
    page.screenshot(path=str(shot))
    assert shot.stat().st_size > 50_000
    problems.assert_none()
    page.close()


def test_a_server_with_a_token_asks_for_it_once(browser, tmp_path):
    token = "correct-horse-battery"
    with LiveServer(tmp_path, token=token) as server:
        page, problems = open_dashboard(browser, server)
        asked = []

        def answer(dialog):
            asked.append(dialog.message)
            dialog.accept(token)

        # (Waiting through Playwright, which is what dispatches the dialog event.)
        page.on("dialog", answer)
        page.locator('#network [data-cpgs="1"]').click()
        expect(page.locator("#cpg-list .cpg")).to_have_count(1, timeout=5_000)
        page.locator('#network [data-cpgs="6"]').click()
        expect(page.locator("#cpg-list .cpg")).to_have_count(6, timeout=5_000)
        assert api_state(server)["network"] == 6
        assert len(asked) == 1 and "token" in asked[0]
        # The first, refused attempt is the one failure the browser saw.
        assert problems.failed_responses == [f"401 {server.url}/api/network"]
        assert problems.console_errors == ["Failed to load resource: the server responded with a status of 401 (Unauthorized)"]
        problems.failed_responses, problems.console_errors = [], []
        problems.assert_none()
        page.close()
