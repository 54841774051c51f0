"""Shared fixtures: every test gets its own database, copied from one migrated template."""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import httpx
import pytest
from burrowlab.app import create_app
from burrowlab.config import Settings
from burrowlab.db import migrate
from fastapi.testclient import TestClient

FINISHED = {"succeeded", "aborted", "failed"}


@pytest.fixture(scope="session")
def template_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("template") / "burrowlab.db"
    migrate(f"sqlite:///{path}")
    return path


@pytest.fixture
def data_dir(tmp_path: Path, template_db: Path) -> Path:
    directory = tmp_path / "data"
    directory.mkdir()
    shutil.copy(template_db, directory / "burrowlab.db")
    return directory


@pytest.fixture(scope="session")
def dask_cluster() -> Iterator[str]:
    """One small cluster for the whole run (an embedded one per app would cost seconds per test).

    The tests that need the embedded LocalCluster or real scheduler and worker processes start their own.
    """
    from distributed import LocalCluster

    cluster = LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",
        silence_logs=logging.WARNING,
    )
    yield cluster.scheduler_address
    cluster.close()


@pytest.fixture
def make_settings(data_dir: Path, dask_cluster: str) -> Callable[..., Settings]:
    def make(**overrides) -> Settings:
        defaults = {
            "data_dir": data_dir,
            "sim_speed": 0.0,
            "queue_poll_s": 0.02,
            "dask_scheduler": dask_cluster,
            "job_cancel_grace_s": 2.0,
            "viser": False,  # tests/live and tests/e2e turn the 3D view on
        }
        return Settings(**{**defaults, **overrides})

    return make


@pytest.fixture
def make_client(make_settings: Callable[..., Settings]) -> Iterator[Callable[..., TestClient]]:
    clients: list[TestClient] = []

    def make(**overrides) -> TestClient:
        client = TestClient(create_app(make_settings(**overrides)))
        client.__enter__()
        clients.append(client)
        return client

    yield make
    for client in reversed(clients):
        client.__exit__(None, None, None)


@pytest.fixture
def client(make_client: Callable[..., TestClient]) -> TestClient:
    return make_client()


def wait_for(predicate: Callable[[], object], timeout_s: float = 30.0, interval_s: float = 0.02) -> object:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval_s)
    raise AssertionError(f"condition not met within {timeout_s} s")


def wait_until_finished(client: TestClient, trial_ids: list[int], timeout_s: float = 60.0) -> list[dict]:
    def done() -> list[dict] | None:
        trials = [client.get(f"/api/trials/{i}").json() for i in trial_ids]
        return trials if all(t["status"] in FINISHED for t in trials) else None

    return wait_for(done, timeout_s)  # type: ignore[return-value]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(data_dir: Path, port: int, timeout_s: float = 60.0, **env: str) -> subprocess.Popen:
    """`burrowlab serve` as its own process, returned once /api/health answers."""
    environment = {**os.environ, "BURROWLAB_DATA_DIR": str(data_dir), "BURROWLAB_PORT": str(port), **env}
    process = subprocess.Popen(
        [sys.executable, "-m", "burrowlab", "serve"],
        env=environment,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its own process group, with its Dask workers: see kill_process_group
    )

    def up() -> bool:
        try:
            return httpx.get(f"http://127.0.0.1:{port}/api/health", timeout=1).status_code == 200
        except httpx.HTTPError:
            return False

    wait_for(up, timeout_s=timeout_s, interval_s=0.1)
    return process


def stop_server(process: subprocess.Popen) -> None:
    process.send_signal(signal.SIGTERM)
    try:
        process.wait(20)
    except subprocess.TimeoutExpired:
        process.kill()
    kill_process_group(process)


def kill_process_group(process: subprocess.Popen) -> None:
    """SIGKILL whatever is left of a server started by start_server (e.g. the workers of a killed server)."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(process.pid, signal.SIGKILL)
