"""With auth on, the dashboard asks for a token, keeps it for the tab, and sends it on calls, streams and links."""

from __future__ import annotations

import csv
import io
import os
import subprocess
import sys
from pathlib import Path

import httpx
import pytest
from playwright.sync_api import expect

from tests.conftest import free_port, start_server, stop_server
from tests.e2e.conftest import NEEDS_BROWSER, shot

pytestmark = NEEDS_BROWSER


@pytest.fixture(scope="module")
def secured_server(tmp_path_factory):
    data = tmp_path_factory.mktemp("e2e-auth")
    created = subprocess.run(
        [sys.executable, "-m", "burrowlab", "token", "create", "--scope", "operate", "--name", "alice"],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, "BURROWLAB_DATA_DIR": str(data)},
    )
    port, viser_port = free_port(), free_port()
    process = start_server(
        data,
        port,
        BURROWLAB_SIM_SPEED="10",
        BURROWLAB_VISER_PORT=str(viser_port),
        BURROWLAB_DASK_WORKERS="1",
        BURROWLAB_AUTH="on",
    )
    base = f"http://127.0.0.1:{port}"
    token = created.stdout.strip().splitlines()[-1]
    try:
        scene = httpx.get(f"{base}/api/live/scene", headers={"Authorization": f"Bearer {token}"}).json()
        yield {"base": base, "port": port, "viser_port": scene["port"], "token": token}
    finally:
        stop_server(process)


def test_sign_in_then_schedule_watch_and_download(make_page, secured_server):
    base, token = secured_server["base"], secured_server["token"]
    page = make_page(secured_server)
    page.goto(f"{base}/#schedule")
    login = page.get_by_test_id("login")
    expect(login).to_be_visible()
    page.get_by_test_id("login-token").fill("blt_wrong")
    login.get_by_role("button").click()
    expect(page.get_by_test_id("login-error")).to_contain_text("not valid")
    shot(page, "login")
    page.get_by_test_id("login-token").fill(token)
    login.get_by_role("button").click()
    expect(page.get_by_test_id("whoami")).to_have_text("alice (operate)")

    page.get_by_test_id("schedule-form").wait_for()
    page.fill("#name", '=HYPERLINK("http://evil.example")')
    page.get_by_test_id("count-input").fill("1")
    page.fill("#duration_s", "10")
    page.get_by_test_id("submit-batch").click()
    page.get_by_text("queued batch").wait_for()

    page.get_by_test_id("nav-live").click()  # the socket carries the token
    page.get_by_text("middle H").wait_for(timeout=30_000)

    page.reload()  # the token stays for the tab
    expect(page.get_by_test_id("whoami")).to_have_text("alice (operate)")
    page.get_by_test_id("nav-trials").click()
    page.locator("[data-testid=trials-table] tbody tr").first.wait_for()
    with page.expect_download() as download_info:
        page.get_by_test_id("batches-csv").click()
    rows = list(csv.DictReader(io.StringIO(Path(download_info.value.path()).read_text())))
    assert rows[0]["name"] == '\'=HYPERLINK("http://evil.example")'  # shown as text by a spreadsheet

    page.get_by_test_id("logout").click()
    expect(page.get_by_test_id("login")).to_be_visible()
    assert httpx.get(f"{base}/api/trials").status_code == 401
    # The browser logs each refused request itself ("status of 401"): asking for a token is this test's point.
    page.console_errors[:] = [e for e in page.console_errors if "status of 401" not in e]
