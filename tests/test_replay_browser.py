"""Replay of a recording in the dashboard (headless Chromium against a real server): the
Live view's panels show the recorded updates, scrubbed and played, read in bounded pages,
while the live robot walks on untouched."""

from __future__ import annotations

import re

import httpx
import pytest
from conftest import open_dashboard, screenshots  # the browser fixture is there too
from live_server import LiveServer, wait_for
from playwright.sync_api import expect

pytestmark = pytest.mark.browser



@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """An unpaced server with one finished recording of more than 3000 updates, walking on."""
    with LiveServer(tmp_path_factory.mktemp("replay"), "--speed", "max") as server, server.client() as api:
        api.put("/api/legs/LM/damage", json={"mode": "ctr_locked"}).raise_for_status()
        api.post("/api/start").raise_for_status()
        rec = api.post("/api/recordings", json={"name": "LM locked walk"}).json()
        wait_for(lambda: api.get(f"/api/recordings/{rec['id']}").json()["rows"], lambda n: n > 3600, 120, 0.5)
        rec = api.delete(f"/api/recordings/{rec['id']}").json()
        api.delete("/api/legs/LM/damage").raise_for_status()
        yield server, rec


def frames(server: LiveServer, rec: dict, start: int, count: int) -> list[dict]:
    return httpx.get(f"{server.url}/api/recordings/{rec['id']}/frames", params={"start": start, "count": count},
                     timeout=10).json()["frames"]


def test_a_recording_replays_through_the_live_panels(browser, recorded):
    server, rec = recorded
    page, problems = open_dashboard(browser, server)
    page_requests = []
    page.on("request", lambda r: "/frames?" in r.url and page_requests.append(r.url))
    page.get_by_role("tab", name="Experiments").click()
    page.get_by_role("button", name="Replay LM locked walk").click()
    # The Live view, with the replay bar; the live controls rest.
    expect(page.get_by_role("region", name="Replay of a recording")).to_be_visible()
    expect(page.locator("#view-live")).to_be_visible()
    page.wait_for_function("window.dashboard.frame.row === 0")
    assert page.evaluate("document.querySelector('.col-left').inert")

    # Scrub to a row: the plots hold the recorded updates up to it, the trajectory ends
    # where the body was, the leg top view shows the recorded damage.
    row = 1000
    page.locator("#replay-scrub").fill(str(row))
    page.wait_for_function(f"window.dashboard.frame.row === {row}")
    expected = frames(server, rec, row - 399, 400)
    shown = page.evaluate("""() => { const d = window.dashboard.plots.motorPlot.plot.data;
        return {steps: Array.from(d[0]), ctr: Array.from(d[2])}; }""")
    assert page.evaluate("window.dashboard.plots.motorLeg.value") == "RM"
    assert shown["steps"] == [f["step"] for f in expected]
    assert shown["ctr"] == [f["motors"][7] for f in expected]  # CTr of RM: motor CR1
    path_end = page.evaluate("window.dashboard.history.path.at(-1)")
    assert path_end == [expected[-1]["pose"]["x"], expected[-1]["pose"]["y"]]
    expect(page.locator('#legs-svg [data-leg="LM"]')).to_have_attribute("data-damage", "ctr_locked")
    # In the live header's words (docs/api.md, "Control server API").
    expect(page.locator("#replay-pos")).to_have_text(
        re.compile(rf"robot time \d+\.\d s · update {expected[-1]['step']} · row {row + 1} of {rec['rows']}"))

    # The live robot is untouched: its frames keep coming (the top bar shows them) while
    # the panels hold the replayed row.
    live_step = page.evaluate("window.dashboard.liveFrame.step")
    page.wait_for_function(f"window.dashboard.liveFrame.step > {live_step + 20}")
    assert page.evaluate("window.dashboard.frame.row") == row
    assert httpx.get(server.url + "/api/state", timeout=5).json()["running"]

    # Play at 8x, then pause: the row moves on, then holds.
    page.get_by_label("Replay speed").select_option("8")
    page.get_by_role("button", name="Play the recording").click()
    page.wait_for_function(f"window.dashboard.frame.row > {row + 40}", timeout=10_000)
    page.get_by_role("button", name="Pause the recording").click()
    held = page.evaluate("window.dashboard.frame.row")
    page.wait_for_timeout(500)
    assert page.evaluate("window.dashboard.frame.row") == held
    # The keys: K plays and pauses, the arrows step one update (Shift: twenty).
    page.locator("body").focus()
    page.keyboard.press("k")
    page.wait_for_function(f"window.dashboard.frame.row > {held + 10}", timeout=10_000)
    page.keyboard.press("k")
    held = page.evaluate("window.dashboard.replay.playing ? -1 : window.dashboard.frame.row")
    assert held >= 0
    page.keyboard.press("ArrowRight")
    page.wait_for_function(f"window.dashboard.frame.row === {held + 1}")
    page.keyboard.press("Shift+ArrowLeft")
    page.wait_for_function(f"window.dashboard.frame.row === {held - 19}")
    page.mouse.move(0, 0)
    page.screenshot(path=str(screenshots() / "replay.png"))

    # To the end and back: pages of 500 rows, never more than six held.
    page.locator("#replay-scrub").fill(str(rec["rows"] - 1))
    page.wait_for_function(f"window.dashboard.frame.row === {rec['rows'] - 1}")
    page.locator("#replay-scrub").fill("10")
    page.wait_for_function("window.dashboard.frame.row === 10")
    assert page.evaluate("window.dashboard.replay.pages.size") <= 6
    assert page_requests and all("count=500" in url for url in page_requests)

    # Back to live: the live frames again, the controls work.
    page.get_by_role("button", name="Back to live").click()
    expect(page.get_by_role("region", name="Replay of a recording")).to_be_hidden()
    page.wait_for_function("window.dashboard.frame.row === undefined && window.dashboard.frame === window.dashboard.liveFrame")
    assert not page.evaluate("document.querySelector('.col-left').inert")
    expect(page.locator('#legs-svg [data-leg="LM"]')).to_have_attribute("data-damage", "")
    problems.assert_none()
    page.close()
