"""Shared test fixtures: the headless browser and a dashboard page that records what goes
wrong (web/README.md; used by tests/test_browser.py and tests/test_compensate_browser.py),
and a real server on the MBoard emulator (tests/live_mboard.py)."""

from __future__ import annotations

import os
from pathlib import Path
from urllib.parse import urlsplit

import pytest
from live_mboard import ServerOnEmulator
from live_server import REPO, LiveServer
from playwright.sync_api import Browser, Page, expect, sync_playwright

def screenshots() -> Path:
    """Where the views' screenshots go: artifacts/, or HEXAPOD_SCREENSHOTS=docs to renew the
    ones docs/ shows (so an ordinary test run leaves the repository as it was)."""
    folder = REPO / os.environ.get("HEXAPOD_SCREENSHOTS", "artifacts")
    folder.mkdir(parents=True, exist_ok=True)
    return folder


CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--no-first-run"]
LOOPBACK_HOSTS = {"127.0.0.1", "localhost", "::1", "[::1]"}
VIEWPORT = {"width": 1440, "height": 900}  # a common laptop screen


@pytest.fixture
def server_on_emulator(tmp_path):
    """``hexapod-cpg serve --backend mboard`` on the board emulator, the link up; both end
    with the test, the emulator the test last plugged in (``replug``) too."""
    rig = ServerOnEmulator(tmp_path)
    try:
        yield rig.start()
    finally:
        rig.close()


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


class PageProblems:
    """What a page did wrong: console errors, exceptions, HTTP errors, non-loopback requests."""

    def __init__(self, page: Page):
        self.console_errors: list[str] = []
        self.page_errors: list[str] = []
        self.failed_responses: list[str] = []
        self.external_requests: list[str] = []
        page.on("console", lambda m: m.type == "error" and self.console_errors.append(m.text))
        page.on("pageerror", lambda e: self.page_errors.append(str(e)))
        page.on("response", lambda r: r.status >= 400 and self.failed_responses.append(f"{r.status} {r.url}"))
        page.on("request", lambda r: self._check_host(r.url))
        page.on("websocket", lambda ws: self._check_host(ws.url))

    def _check_host(self, url: str) -> None:
        parts = urlsplit(url)
        if parts.scheme in ("data", "blob", "about"):
            return
        if parts.hostname not in LOOPBACK_HOSTS:
            self.external_requests.append(url)

    def assert_none(self) -> None:
        assert self.external_requests == [], "requests left loopback"
        assert self.page_errors == []
        assert self.console_errors == []
        assert self.failed_responses == []


def open_dashboard(browser: Browser, server: LiveServer, view3d: bool = False) -> tuple[Page, PageProblems]:
    """A fresh browser context on the dashboard. The 3D view (software WebGL here, a CPU
    hog on 2 cores) only where a test looks at it; the rest use the page's 3D-off switch."""
    page = browser.new_page(viewport=VIEWPORT)
    problems = PageProblems(page)
    page.goto(server.url + ("/" if view3d else "/?3d=off"))
    expect(page.locator("#connection")).to_have_attribute("data-state", "connected", timeout=15_000)
    # Telemetry is flowing once a few frames have been drawn.
    page.wait_for_function("window.dashboard && window.dashboard.telemetry.framesReceived > 5", timeout=10_000)
    return page, problems
