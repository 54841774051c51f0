"""The two deployments: the embedded LocalCluster, and an API pointed at a real `dask scheduler` and
`dask worker` started as separate processes (the docker-compose topology, without Docker)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from burrowlab.app import create_app
from burrowlab.config import Settings
from burrowlab.single import AlreadyRunning, InstanceLock
from fastapi.testclient import TestClient

from tests.conftest import free_port, wait_for
from tests.learning.test_api import finished_trials, train, wait_for_model

DASK = Path(sys.executable).parent / "dask"


def test_the_embedded_cluster_starts_with_the_app_and_runs_a_training_job(data_dir):
    settings = Settings(data_dir=data_dir, sim_speed=0, dask_workers=1, queue_poll_s=0.02)
    with TestClient(create_app(settings)) as client:
        health = client.get("/api/health").json()
        assert health["jobs"]["embedded"] is True and health["jobs"]["scheduler"].startswith("tcp://127.0.0.1")
        finished_trials(client, count=2, duration_s=5)
        model = wait_for_model(client, train(client, epochs=2)["model_id"])
        assert model["status"] == "ready"


@pytest.fixture
def external_cluster(tmp_path):
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    scheduler = subprocess.Popen(
        [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    worker = subprocess.Popen(
        [
            str(DASK),
            "worker",
            address,
            "--nthreads",
            "1",
            "--nworkers",
            "1",
            "--no-dashboard",
            "--local-directory",
            str(tmp_path / "worker"),
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        from distributed import Client

        def has_worker() -> bool:
            try:
                with Client(address, timeout="2s") as probe:
                    return len(probe.scheduler_info()["workers"]) == 1
            except OSError:
                return False

        wait_for(has_worker, timeout_s=60, interval_s=0.5)
        yield address
    finally:
        for process in (worker, scheduler):
            process.terminate()
        for process in (worker, scheduler):
            try:
                process.wait(20)
            except subprocess.TimeoutExpired:
                process.kill()


def test_scale_out_an_api_on_an_external_scheduler_and_worker(data_dir, external_cluster):
    settings = Settings(data_dir=data_dir, sim_speed=0, dask_scheduler=external_cluster, queue_poll_s=0.02)
    with TestClient(create_app(settings)) as client:
        assert client.get("/api/health").json()["jobs"] == {"scheduler": external_cluster, "embedded": False}
        finished_trials(client, count=3, duration_s=5)
        model = wait_for_model(client, train(client, epochs=3)["model_id"])
        assert model["status"] == "ready" and len(model["training_curve"]["epoch"]) == 3


def test_a_second_server_on_the_same_data_dir_refuses_to_start(make_client, make_settings):
    make_client()
    with pytest.raises(AlreadyRunning, match="already running"), TestClient(create_app(make_settings())):
        pass


def test_an_unreachable_scheduler_is_a_clear_start_up_error(data_dir):
    address = f"tcp://127.0.0.1:{free_port()}"
    settings = Settings(data_dir=data_dir, sim_speed=0, dask_scheduler=address, dask_connect_timeout_s=1)
    with pytest.raises(RuntimeError, match="BURROWLAB_DASK_SCHEDULER"), TestClient(create_app(settings)):
        pass
    InstanceLock(data_dir).acquire()  # the failed start let go of the data directory
