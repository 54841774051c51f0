"""The browser and pages for the dashboard tests: every page fails its test on a console error or a request to
any host but the app's and viser's loopback ports."""

from __future__ import annotations

import os
from pathlib import Path
from urllib.parse import urlparse

import pytest
from playwright.sync_api import expect

ARTIFACTS = Path(__file__).resolve().parent / "artifacts"
CHROMIUM = Path(os.environ.get("BURROWLAB_CHROMIUM", "/usr/bin/chromium"))
DIST = Path(__file__).resolve().parents[2] / "frontend" / "dist" / "index.html"
NEEDS_BROWSER = [
    pytest.mark.skipif(not CHROMIUM.exists(), reason=f"NOT RUN: no Chromium at {CHROMIUM} (apt-get install chromium)"),
    pytest.mark.skipif(not DIST.exists(), reason="NOT RUN: the front end is not built (make frontend)"),
]


def shot(tab, name: str) -> None:
    ARTIFACTS.mkdir(exist_ok=True)
    tab.screenshot(path=str(ARTIFACTS / f"{name}.png"), full_page=True)


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    expect.set_options(timeout=30_000)
    with sync_playwright() as playwright:
        instance = playwright.chromium.launch(
            executable_path=str(CHROMIUM),
            args=[
                "--no-sandbox",
                "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--no-first-run",
            ],
        )
        yield instance
        instance.close()


@pytest.fixture
def make_page(browser):
    opened = []

    def make(server):
        context = browser.new_context(accept_downloads=True, viewport={"width": 1400, "height": 900})
        tab = context.new_page()
        tab.console_errors = []
        tab.foreign_requests = []
        allowed = {f"127.0.0.1:{server['port']}", f"127.0.0.1:{server['viser_port']}"}
        tab.on("console", lambda message: message.type == "error" and tab.console_errors.append(message.text))
        tab.on("pageerror", lambda error: tab.console_errors.append(str(error)))

        def check(request) -> None:
            url = urlparse(request.url)
            if url.scheme in ("http", "https", "ws", "wss") and url.netloc not in allowed:
                tab.foreign_requests.append(request.url)

        tab.on("request", check)
        opened.append((context, tab))
        return tab

    yield make
    for context, tab in opened:
        context.close()
        assert tab.foreign_requests == [], "requests left the machine"
        assert tab.console_errors == [], "console errors"
