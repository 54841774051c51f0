"""The same service on PostgreSQL (docker-compose's database). Runs when BURROWLAB_TEST_POSTGRES_URL names an
empty database it may own, e.g. postgresql+psycopg://burrowlab:burrowlab@127.0.0.1/burrowlab_test;
otherwise it is skipped, and the skip says so in the test summary."""

from __future__ import annotations

import os

import pytest
from burrowlab.app import create_app
from burrowlab.config import Settings
from fastapi.testclient import TestClient
from sqlalchemy import create_engine, text

from tests.conftest import wait_until_finished
from tests.learning.test_api import train, wait_for_model

URL = os.environ.get("BURROWLAB_TEST_POSTGRES_URL")

pytestmark = pytest.mark.skipif(
    not URL, reason="NOT RUN: set BURROWLAB_TEST_POSTGRES_URL to test against PostgreSQL (SQLite is tested)"
)


@pytest.fixture
def postgres_url() -> str:
    assert URL
    engine = create_engine(URL)
    with engine.begin() as connection:
        connection.execute(text("DROP SCHEMA public CASCADE"))
        connection.execute(text("CREATE SCHEMA public"))
    engine.dispose()
    return URL


def test_trials_csv_training_and_restart_on_postgres(postgres_url, tmp_path, dask_cluster):
    settings = Settings(
        data_dir=tmp_path, database_url=postgres_url, sim_speed=0, dask_scheduler=dask_cluster, queue_poll_s=0.02
    )
    with TestClient(create_app(settings)) as client:
        batch = client.post("/api/batches", json={"strategy": "random", "count": 3, "duration_s": 5}).json()
        trials = wait_until_finished(client, batch["trial_ids"])
        assert all(t["status"] == "succeeded" and t["n_samples"] == 13 for t in trials)
        assert client.post("/api/batches", json={"strategy": "random", "count": 0}).status_code == 422
        csv_text = client.get("/api/datasets/samples.csv").text
        assert len(csv_text.splitlines()) == 1 + 3 * 13
        model = wait_for_model(client, train(client, epochs=2)["model_id"])
        assert model["status"] == "ready"
    with TestClient(create_app(settings)) as client:
        assert client.get("/api/datasets/samples.csv").text == csv_text
        assert client.get(f"/api/models/{model['id']}").json()["weights_sha256"] == model["weights_sha256"]
