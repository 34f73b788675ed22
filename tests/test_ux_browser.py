"""The dashboard's controls and words (headless Chromium against a real server): Start
refused in the UI while the e-stop is latched, keyboard shortcuts and their "?" overlay,
frozen plots and their window, no negative zeros, loop jitter in the top bar, whole labels,
a layout that does not jump."""

from __future__ import annotations

import httpx
import pytest
from conftest import open_dashboard, screenshots  # the browser fixture is there too
from live_server import LiveServer, wait_for
from playwright.sync_api import expect

pytestmark = pytest.mark.browser



@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with LiveServer(tmp_path_factory.mktemp("ux")) as s:
        yield s


def state(server: LiveServer) -> dict:
    return httpx.get(server.url + "/api/state", timeout=5).json()


@pytest.fixture()
def paused(server):
    with server.client() as api:
        api.delete("/api/estop").raise_for_status()
        api.post("/api/pause").raise_for_status()
        api.post("/api/reset").raise_for_status()
    return server


def test_start_is_disabled_with_a_reason_while_the_estop_is_latched(browser, paused):
    page, problems = open_dashboard(browser, paused)
    start = page.get_by_role("button", name="▶ Start")
    expect(start).to_be_enabled()
    expect(page.locator("#clock-t")).to_contain_text("· paused")
    httpx.post(paused.url + "/api/estop", timeout=5).raise_for_status()
    expect(start).to_be_disabled()
    expect(page.locator("#clock-t")).to_contain_text("· e-stop")
    expect(start).to_have_attribute("title", "Clear the e-stop first")
    page.get_by_role("button", name="Clear e-stop").click()
    expect(start).to_be_enabled()
    expect(start).to_have_attribute("title", "Start walking")
    problems.assert_none()
    page.close()


def test_keyboard_shortcuts_and_their_overlay(browser, paused):
    page, problems = open_dashboard(browser, paused)
    page.keyboard.press("?")
    overlay = page.get_by_role("dialog", name="Keyboard")
    expect(overlay).to_be_visible()
    for text in ("e-stop", "start or pause", "reset", "freeze", "replay: play or pause"):
        expect(overlay).to_contain_text(text)
    page.mouse.move(0, 0)
    page.locator(".help-box").screenshot(path=str(screenshots() / "keyboard.png"))
    page.get_by_role("button", name="Close").click()
    expect(overlay).to_be_hidden()

    page.keyboard.press("p")  # start
    assert wait_for(lambda: state(paused)["running"], bool, 15)
    page.wait_for_function("window.dashboard.liveFrame.running && window.dashboard.liveFrame.step > 30")
    page.keyboard.press("f")  # freeze: the plots hold while frames go on arriving
    expect(page.get_by_role("button", name="▶ Resume")).to_be_visible()
    held = page.evaluate("Array.from(window.dashboard.plots.cpgPlot.plot.data[0])")
    step = page.evaluate("window.dashboard.liveFrame.step")
    page.wait_for_function(f"window.dashboard.liveFrame.step > {step + 10}")
    assert page.evaluate("Array.from(window.dashboard.plots.cpgPlot.plot.data[0])") == held
    page.keyboard.press("f")
    page.wait_for_function(f"window.dashboard.plots.cpgPlot.plot.data[0].at(-1) > {held[-1]}")
    page.keyboard.press("p")  # pause
    assert wait_for(lambda: state(paused)["running"], lambda r: r is False, 15) is False
    page.keyboard.press("Backspace")  # reset
    assert wait_for(lambda: state(paused)["step"], lambda s: s == 0, 15) == 0

    # Escape is still the e-stop, and P then says why it cannot start.
    page.keyboard.press("?")
    page.keyboard.press("Escape")
    expect(overlay).to_be_hidden()
    assert wait_for(lambda: state(paused)["estop"], bool, 15)
    page.keyboard.press("p")
    expect(page.locator(".toast.error")).to_contain_text("Clear the e-stop first")
    assert not state(paused)["running"]
    problems.assert_none()
    page.close()


def test_the_plot_window_is_chosen_for_every_time_plot(browser, paused):
    page, problems = open_dashboard(browser, paused)
    span = "(p) => { const s = window.dashboard.plots[p].plot.scales.x; return s.max - s.min; }"
    assert page.evaluate(span, "cpgPlot") == 120 and page.evaluate(span, "motorPlot") == 400
    page.get_by_label("Window of the time plots (controller updates)").select_option("800")
    assert page.evaluate(span, "cpgPlot") == 800 and page.evaluate(span, "motorPlot") == 800
    assert page.evaluate("window.dashboard.plots.gaitWindow") == 800
    page.get_by_label("Window of the time plots (controller updates)").select_option("auto")
    assert page.evaluate(span, "cpgPlot") == 120
    problems.assert_none()
    page.close()


def test_no_negative_zeros(browser, paused):
    page, problems = open_dashboard(browser, paused)
    # One synchronous render of the readouts from a frame whose values round to zero.
    shown = page.evaluate("""() => {
        const p = window.dashboard.plots;
        p.renderTrajectory(window.dashboard.history, {pose: null,
            odometry: {distance_m: -0.0001, lateral_deviation_m: -0.00001, heading_change_deg: -0.01}});
        return ["odo-distance", "odo-lateral", "odo-heading"].map((id) => document.getElementById(id).textContent); }""")
    assert shown == ["0.00 m", "0.0 cm", "0.0 °"]
    problems.assert_none()
    page.close()


def test_loop_jitter_turns_the_top_bar_amber_then_red(browser, paused):
    page, problems = open_dashboard(browser, paused)
    # At 20 Hz the period is 50 ms: amber over 5 ms, red over 25 ms; the same render as a frame's.
    levels = page.evaluate("""() => [2, 6, 30].map((ms) => {
        const f = window.dashboard.liveFrame;
        window.dashboard.runControls.render({...f, loop: {...f.loop, target_hz: 20, jitter_ms_p99: ms}});
        const el = document.getElementById("clock-loop");
        return [el.dataset.level, getComputedStyle(el).backgroundColor]; })""")
    assert [lv for lv, _ in levels] == ["ok", "warn", "bad"]
    assert levels[1][1] == "rgb(245, 158, 11)" and levels[2][1] == "rgb(220, 38, 38)"
    problems.assert_none()
    page.close()


@pytest.mark.parametrize("width", [1280, 800])
def test_period_labels_are_whole_and_the_middle_column_holds_still(browser, paused, width):
    page, problems = open_dashboard(browser, paused)
    page.set_viewport_size({"width": width, "height": 800})
    # Every period select is wide enough for its longest option.
    cut = page.evaluate("""() => [...document.querySelectorAll('#cpg-list select')].filter((sel) => {
        const ctx = document.createElement('canvas').getContext('2d');
        ctx.font = getComputedStyle(sel).font;
        const text = Math.max(...[...sel.options].map((o) => ctx.measureText(o.text).width));
        return sel.clientWidth < text + 24; }).map((sel) => sel.getAttribute('aria-label'))""")
    assert cut == []
    # Choosing a leg (its description wraps) and breaking it moves nothing in the middle column.
    top = lambda: page.locator("#plot-motor").bounding_box()["y"]  # noqa: E731
    before = top()
    page.locator('#legs-svg [data-leg="LM"]').click()
    page.get_by_role("button", name="CTr locked").click()
    expect(page.locator("#comp-hint")).to_contain_text("LM damaged")
    assert top() == before
    httpx.delete(paused.url + "/api/legs/LM/damage", timeout=5).raise_for_status()
    problems.assert_none()
    page.close()


def test_a_refusal_is_worded_for_the_page_not_for_a_script(browser, paused):
    page, problems = open_dashboard(browser, paused)
    httpx.post(paused.url + "/api/estop", timeout=5).raise_for_status()
    page.wait_for_function("window.dashboard.liveFrame.estop")
    page.evaluate("window.dashboard.send('POST', '/api/start')")  # what a stale button would send
    toast = page.locator(".toast.error")
    expect(toast).to_contain_text("Start: ")
    assert "/api/" not in toast.inner_text() and "POST" not in toast.inner_text()
    assert problems.failed_responses == [f"409 {paused.url}/api/start"]
    problems.failed_responses, problems.console_errors = [], []
    problems.assert_none()
    page.close()


def test_an_experiment_condition_walks_live_beside_its_trials(browser, paused):
    settings = {"n_cpgs": 3, "periods": [6, 6, 6], "synchronized": [True, True], "damage": {"RH": "ctr_locked"},
                "distance_m": 0.05, "max_time_s": 20, "warmup_updates": 100, "settle_s": 0.5}
    with paused.client() as api:
        job = api.post("/api/experiments", json={"name": "custom", "trials": 1, "seed": 0, "settings": settings}).json()
        done = wait_for(lambda: api.get(f"/api/experiments/{job['id']}").json(), lambda j: j["status"] == "done", 120, 0.5)
    assert done["status"] == "done"
    page, problems = open_dashboard(browser, paused)
    page.get_by_role("tab", name="Experiments").click()
    page.locator(f'#exp-list li[data-id="{job["id"]}"] button.show').click()
    page.get_by_role("button", name="Walk custom live").click()
    status = page.locator("#exp-live")
    expect(status).to_contain_text("custom: live walk from the origin")
    expect(status).to_contain_text("the experiment's mean", timeout=60_000)
    page.mouse.move(0, 0)
    page.locator("#view-experiments .col-wide .panel").screenshot(path=str(screenshots() / "experiment-live.png"))
    live = page.evaluate("window.dashboard.experiments.live.walk")
    assert live["distance"] == 0.05 and live["predicted"] == done["result"]["summary"]["custom"]["deviation_mean_m"]
    s = state(paused)
    assert s["running"] and [c["period"] for c in s["cpgs"]] == [6, 6, 6] and s["legs"]["RH"]["damage"] == "ctr_locked"
    httpx.delete(paused.url + "/api/legs/RH/damage", timeout=5).raise_for_status()
    problems.assert_none()
    page.close()
