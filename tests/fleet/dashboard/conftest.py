"""Fixtures for the dashboard: a real ``btfleet dashboard`` process, Debian's Chromium driven by Playwright.

The browser is shared by the module's tests (it is a tool, not one of our components); every test gets
its own dashboard process, router, fleet and browser context. A page that throws a JavaScript error fails
its test.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tests.conftest import REPO, btfleet_cmd, read_line_with
from tests.world_server.conftest import robots, start_world  # noqa: F401 (fixtures of the real world process)

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
DOCS_IMG = REPO / "docs" / "img"


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.exists():
        pytest.skip("Debian's chromium is not installed (/usr/bin/chromium); .ci/run installs it")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        chromium = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield chromium
        chromium.close()


@pytest.fixture
def page(browser):
    """A fresh page (1400x900) whose JavaScript errors fail the test."""
    context = browser.new_context(viewport={"width": 1400, "height": 900}, accept_downloads=True)
    pg = context.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda exc: errors.append(str(exc)))
    pg.set_default_timeout(45_000)  # a real fleet on two loaded cores can take a while to show
    yield pg
    context.close()
    assert errors == [], f"JavaScript errors on the page: {errors}"


@pytest.fixture
def dashboard(spawn, router_endpoint, fleet):
    """Start ``btfleet dashboard`` on a free port; returns its URL."""

    def start(*args: str) -> str:
        proc = spawn(btfleet_cmd("dashboard", "--fleet", fleet, "--connect", router_endpoint, "--port", "0", *args))
        line = read_line_with(proc, "dashboard ready", timeout=20)
        return line.split()[2]

    return start


def screenshot(page, name: str) -> None:
    """Keep a picture for the docs when BTFLEET_SCREENSHOTS=1 (the committed ones come from such a run)."""
    if os.environ.get("BTFLEET_SCREENSHOTS") == "1":
        DOCS_IMG.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(DOCS_IMG / name))
