"""The dashboard's "Compensate damage" button in headless Chromium against a real server
(docs/compensation.md): disabled while the robot is healthy, starts a search for the live damage, shows
progress and the best setting, draws the before/after walks, applies and cancels."""

from __future__ import annotations

import json
import re

import httpx
import pytest
from conftest import open_dashboard, screenshots  # the browser fixture is there too
from live_server import LiveServer
from playwright.sync_api import expect

pytestmark = pytest.mark.browser

#: Short walks so the search takes seconds: the page is under test here, not the search.
SHORT_SEARCH = {"method": "sa", "budget": 4, "settings": {"distance_m": 0.2, "settle_s": 0.5, "warmup_updates": 300}}


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with LiveServer(tmp_path_factory.mktemp("compensate-browser"), "--speed", "4") as s:
        with s.client() as api:
            api.post("/api/start").raise_for_status()
        yield s


def canvas_colours(page, selector: str) -> dict[str, int]:
    """How many pixels of the canvas are clearly red, clearly green and clearly blue."""
    return page.evaluate("""(sel) => {
        const c = document.querySelector(sel), d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let red = 0, green = 0, blue = 0;
        for (let i = 0; i < d.length; i += 4) {
            if (d[i] > 180 && d[i + 1] < 90 && d[i + 2] < 90) red++;
            if (d[i] < 90 && d[i + 1] > 130 && d[i + 2] < 120) green++;
            if (d[i] < 90 && d[i + 1] < 140 && d[i + 2] > 180) blue++;
        }
        return { red, green, blue };
    }""", selector)


def test_compensate_button_searches_shows_the_walks_applies_and_cancels(browser, server):
    page, problems = open_dashboard(browser, server)
    start = page.get_by_role("button", name="Compensate damage")
    expect(start).to_be_disabled()
    expect(page.locator("#comp-hint")).to_contain_text("no leg is damaged")

    page.locator('#legs-svg [data-leg="RF"]').click()
    page.get_by_role("button", name="CTr locked").click()
    expect(start).to_be_enabled()
    expect(page.locator("#comp-hint")).to_contain_text("RF damaged")

    page.evaluate(f"window.dashboard.compensate.search = {json.dumps(SHORT_SEARCH)}")
    start.click()
    expect(start).to_be_disabled()
    status = page.locator("#comp-status")
    expect(status).to_contain_text(re.compile("queued|running"))
    expect(status).to_contain_text("done", timeout=60_000)
    expect(page.locator("#comp-progress")).to_have_attribute("value", "100")
    expect(page.locator("#comp-best")).to_contain_text(re.compile(r"best: front \d · middle (synced|\d) · hind (synced|\d)"))
    expect(page.locator("#comp-walks")).to_contain_text("uncompensated (front 4 · middle synced · hind synced)")
    expect(page.locator("#comp-trajectory")).to_be_visible()
    colours = canvas_colours(page, "#comp-trajectory")
    assert colours["red"] > 20 and colours["green"] > 20, colours

    job = httpx.get(f"{server.url}/api/compensate", timeout=5).json()[0]
    assert job["status"] == "done" and job["request"]["damage"] == {"RF": "ctr_locked"}
    assert job["request"]["cpgs"] == 3 and job["request"]["budget"] == 4
    page.get_by_role("button", name="Apply now").click()
    expect(page.get_by_role("button", name=re.compile("Applied"))).to_be_visible()
    expect(page.locator("#comp-live")).to_contain_text("not the walk the search predicted")
    cpgs = httpx.get(f"{server.url}/api/state", timeout=5).json()["cpgs"]
    assert [c["period"] for c in cpgs] == job["best"]["periods"]
    assert [c["synchronized"] for c in cpgs] == job["best"]["synchronized"]

    # Apply and walk again: from the origin after the warm-up, measured as the search measured
    # it (at its distance along the line), beside the prediction, its path on the same plot.
    page.get_by_role("button", name="Apply and walk again").click()
    live = page.locator("#comp-live")
    expect(live).to_contain_text("live walk from the origin")
    expect(live).to_contain_text("predicted", timeout=60_000)
    measured = page.evaluate("window.dashboard.compensate.live")
    predicted = job["result"]["after"]["lateral_deviation_m"]
    assert measured["predicted"] == predicted and measured["distance"] == SHORT_SEARCH["settings"]["distance_m"]
    assert f"{100 * measured['result']:.1f} cm at 0.2 m, predicted {100 * predicted:.1f} cm".replace("-0.0 ", "0.0 ") in live.inner_text()
    assert measured["points"][0][0] < 0.05 <= SHORT_SEARCH["settings"]["distance_m"] <= measured["points"][-1][0]
    state = httpx.get(f"{server.url}/api/state", timeout=5).json()
    assert state["running"] and [c["period"] for c in state["cpgs"]] == job["best"]["periods"]
    colours = canvas_colours(page, "#comp-trajectory")
    assert colours["blue"] > 10, colours
    page.mouse.move(0, 0)
    page.locator(".compensate").screenshot(path=str(screenshots() / "compensate-live.png"))

    # A long search, cancelled from the page.
    page.evaluate(f"window.dashboard.compensate.search = {json.dumps({**SHORT_SEARCH, 'budget': 200})}")
    start.click()
    expect(status).to_contain_text(re.compile(r"running · [1-9]\d* of 200 walks"), timeout=30_000)
    page.get_by_role("button", name="Cancel").click()
    expect(status).to_contain_text("cancelled", timeout=30_000)
    expect(page.get_by_role("button", name="Cancel")).to_be_hidden()
    expect(start).to_be_enabled()
    assert httpx.get(f"{server.url}/api/compensate", timeout=5).json()[0]["status"] == "cancelled"
    problems.assert_none()
    page.close()


def test_compensate_button_is_disabled_again_when_the_leg_is_repaired(browser, server):
    page, problems = open_dashboard(browser, server)
    start = page.get_by_role("button", name="Compensate damage")
    httpx.put(f"{server.url}/api/legs/LH/damage", json={"mode": "lifted"}, timeout=5).raise_for_status()
    expect(start).to_be_enabled()
    expect(page.locator("#comp-hint")).to_contain_text("LH damaged")
    for leg in ("RF", "LH"):
        httpx.delete(f"{server.url}/api/legs/{leg}/damage", timeout=5).raise_for_status()
    expect(start).to_be_disabled()
    expect(page.locator("#comp-hint")).to_contain_text("no leg is damaged")
    problems.assert_none()
    page.close()


def test_compensate_button_searches_the_live_grouping(browser, server):
    page, problems = open_dashboard(browser, server)
    httpx.put(f"{server.url}/api/network", json={"cpgs": 6}, timeout=5).raise_for_status()
    httpx.put(f"{server.url}/api/legs/RH/damage", json={"mode": "ctr_locked"}, timeout=5).raise_for_status()
    start = page.get_by_role("button", name="Compensate damage")
    expect(start).to_be_enabled()
    page.evaluate(f"window.dashboard.compensate.search = {json.dumps({**SHORT_SEARCH, 'budget': 200})}")
    start.click()
    expect(page.locator("#comp-status")).to_contain_text(re.compile("queued|running"))
    job = httpx.get(f"{server.url}/api/compensate", timeout=5).json()[0]
    assert job["request"]["cpgs"] == 6 and job["request"]["damage"] == {"RH": "ctr_locked"}
    httpx.delete(f"{server.url}/api/compensate/{job['id']}", timeout=5).raise_for_status()
    httpx.delete(f"{server.url}/api/legs/RH/damage", timeout=5).raise_for_status()
    problems.assert_none()
    page.close()
