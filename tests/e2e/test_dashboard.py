"""The dashboard in a real Chromium (Debian's, driven by Playwright) against a real server on loopback.

Needs /usr/bin/chromium (`.ci/run` installs it) and the built front end (`make test` builds it). Screenshots of
every page land in tests/e2e/artifacts/.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import httpx
import pytest
from playwright.sync_api import expect

from tests.conftest import free_port, start_server, stop_server, wait_for
from tests.e2e.conftest import NEEDS_BROWSER, shot

pytestmark = NEEDS_BROWSER


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    data = tmp_path_factory.mktemp("e2e")
    port, viser_port = free_port(), free_port()
    process = start_server(
        data, port, BURROWLAB_SIM_SPEED="10", BURROWLAB_VISER_PORT=str(viser_port), BURROWLAB_DASK_WORKERS="1"
    )
    base = f"http://127.0.0.1:{port}"
    try:
        yield {"base": base, "port": port, "viser_port": httpx.get(f"{base}/api/live/scene").json()["port"]}
    finally:
        stop_server(process)


@pytest.fixture
def page(make_page, server):
    return make_page(server)


def test_schedule_watch_list_and_download(page, server):
    base = server["base"]
    page.goto(f"{base}/#schedule")
    page.get_by_test_id("schedule-form").wait_for()
    page.get_by_test_id("strategy-select").select_option("sinusoid")
    page.get_by_test_id("count-input").fill("2")
    page.fill("#duration_s", "20")
    page.fill("#amplitude_deg", "45")
    shot(page, "schedule")
    page.get_by_test_id("submit-batch").click()
    page.get_by_text("queued batch").wait_for()

    page.get_by_test_id("nav-live").click()
    expect(page.get_by_test_id("queue-state")).to_have_text("running", timeout=30_000)
    page.get_by_text("middle H").wait_for(timeout=30_000)  # a sample arrived over the WebSocket
    assert page.evaluate("window.burrowlabLive.points()") > 0
    assert page.locator("[data-testid=live-chart] canvas").count() >= 1
    frame = page.frame_locator("[data-testid=pose-view] iframe")
    frame.locator("canvas").first.wait_for(timeout=60_000)
    page.wait_for_timeout(1500)
    shot(page, "live")

    wait_for(
        lambda: (
            httpx.get(f"{base}/api/queue").json()["state"] == "idle"
            and httpx.get(f"{base}/api/trials", params={"status": "succeeded"}).json()["total"] >= 2
        ),
        timeout_s=90,
    )
    page.get_by_test_id("nav-trials").click()
    page.locator("[data-testid=trials-table] tbody tr").nth(1).wait_for()
    assert page.locator("[data-testid=trials-table] tbody tr").count() == 2
    shot(page, "trials")
    with page.expect_download() as download_info:
        page.get_by_test_id("csv-download").click()
    rows = list(csv.DictReader(io.StringIO(Path(download_info.value.path()).read_text())))
    trials = httpx.get(f"{base}/api/trials").json()["items"]
    assert len(rows) == sum(t["n_samples"] for t in trials) and "height_mid_cm" in rows[0]

    page.locator("[data-testid=trials-table] tbody tr a").first.click()
    page.frame_locator("[data-testid=replay]").locator("canvas").first.wait_for(timeout=60_000)
    page.wait_for_timeout(1500)
    shot(page, "trial-replay")

    page.get_by_test_id("nav-results").click()
    page.locator("[data-testid=results-chart] canvas").first.wait_for()
    shot(page, "results")
    for name in ("models", "plans"):
        page.get_by_test_id(f"nav-{name}").click()
        page.get_by_role("heading", name=name.capitalize()).wait_for()
        shot(page, name)


def test_a_bad_value_shows_the_servers_error_beside_the_field(page, server):
    page.goto(f"{server['base']}/#schedule")
    page.get_by_test_id("schedule-form").wait_for()
    page.get_by_test_id("strategy-select").select_option("epsilon_greedy")
    page.fill("#epsilon", "1.5")
    page.get_by_test_id("count-input").fill("0")
    page.get_by_test_id("submit-batch").click()
    page.locator("[data-error-for=count]").get_by_text("greater than or equal to 1").wait_for()
    page.locator("[data-error-for=epsilon]").get_by_text("less than or equal to 1").wait_for()
    shot(page, "schedule-errors")
    assert httpx.get(f"{server['base']}/api/batches").json() == [] or all(
        b["strategy"] != "epsilon_greedy" for b in httpx.get(f"{server['base']}/api/batches").json()
    )
    # The browser logs the rejected request itself ("status of 422"); that rejection is this test's point.
    page.console_errors[:] = [e for e in page.console_errors if "status of 422" not in e]


def test_the_estop_button_is_on_every_page_and_latches(page, server):
    base = server["base"]
    for name in ("live", "schedule", "results"):
        page.goto(f"{base}/#{name}")
        expect(page.get_by_test_id("estop")).to_be_visible()
    page.get_by_test_id("estop").click()
    expect(page.get_by_test_id("estop-state")).to_have_text("e-stop latched")
    assert httpx.get(f"{base}/api/robot").json()["estop"] is True
    page.get_by_test_id("estop-clear").click()
    expect(page.get_by_test_id("estop-state")).to_have_text("")
    assert httpx.get(f"{base}/api/robot").json()["estop"] is False
