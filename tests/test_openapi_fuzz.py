"""Schemathesis against the app's own OpenAPI schema: every operation, a bounded number of generated requests
each (valid and invalid), on one running app with real data. No response may be a 500, and every response must
match what the schema documents (status code, content type, headers, body).

Schemathesis' pytest plugin does not work with pytest 9 here (it reads a private attribute pytest removed), so
the operations are parametrized by hand and each is driven by Hypothesis through ``operation.as_strategy()``.
"""

from __future__ import annotations

import os
from pathlib import Path
from tempfile import gettempdir

import pytest
import schemathesis
from burrowlab.app import create_app
from burrowlab.auth import service as tokens
from burrowlab.auth.models import Scope
from burrowlab.config import Settings
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from schemathesis import checks

from tests.conftest import wait_for

EXAMPLES_PER_OPERATION = int(os.environ.get("BURROWLAB_FUZZ_EXAMPLES", "20"))


class FuzzedApp:
    """The app Schemathesis calls. Its client would start the app's lifespan (robot, cluster) on every request,
    so lifespan messages are answered here, and requests go to the app that the fixture started once."""

    def __init__(self) -> None:
        # Only serves the schema until the fixture swaps in a started app; never started, it touches no disk.
        self.app = create_app(Settings(data_dir=Path(gettempdir()) / "burrowlab-schema-only", viser=False))

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "lifespan":
            await self.app(scope, receive, send)
            return
        while True:
            message = await receive()
            if message["type"] == "lifespan.startup":
                await send({"type": "lifespan.startup.complete"})
            elif message["type"] == "lifespan.shutdown":
                await send({"type": "lifespan.shutdown.complete"})
                return


TARGET = FuzzedApp()
SCHEMA = schemathesis.openapi.from_asgi("/openapi.json", TARGET)
OPERATIONS = {op.label: op for op in (result.ok() for result in SCHEMA.get_all_operations())}


@pytest.fixture(scope="module", autouse=True)
def running_app(tmp_path_factory):
    """A few finished trials, a model and a plan, so that generated ids often find something.

    The app has its own embedded Dask cluster, closed at the end, so that generated training and planning jobs
    stop with it; its simulator runs at real time, so that generated batches cost little while they run."""
    data_dir = tmp_path_factory.mktemp("fuzz")
    seeded = Settings(data_dir=data_dir, sim_speed=0.0, dask_workers=1, viser=False, queue_poll_s=0.02)
    with TestClient(create_app(seeded)) as client:
        batch = client.post("/api/batches", json={"strategy": "random", "count": 3, "duration_s": 4, "rate_hz": 5})
        ids = batch.json()["trial_ids"]
        wait_for(lambda: all(client.get(f"/api/trials/{i}").json()["status"] == "succeeded" for i in ids))
        model = client.post("/api/models", json={"epochs": 1}).json()
        wait_for(lambda: client.get(f"/api/models/{model['model_id']}").json()["status"] == "ready", 120)
        client.post(f"/api/models/{model['model_id']}/alias", json={"alias": "champion"})
        plan = client.post("/api/plans", json={"model_id": model["model_id"], "steps": 5}).json()
        wait_for(lambda: client.get(f"/api/plans/{plan['plan_id']}").json()["status"] == "ready", 120)
    app = create_app(Settings(data_dir=data_dir, sim_speed=1.0, dask_workers=1, viser=True, viser_port=0, auth="on"))
    with TestClient(app):
        TARGET.app = app
        yield


def test_every_operation_is_fuzzed():
    assert len(OPERATIONS) >= 45


@pytest.mark.parametrize("label", sorted(OPERATIONS))
def test_no_operation_fails_or_breaks_its_schema(label):
    @given(case=OPERATIONS[label].as_strategy())
    @settings(
        max_examples=EXAMPLES_PER_OPERATION,
        deadline=None,
        suppress_health_check=list(HealthCheck),
        derandomize=True,  # the same requests on every run: a failure here is reproducible
        database=None,
    )
    def fuzz(case) -> None:
        # A fresh admin token for each request: a generated DELETE /api/tokens/{id} may revoke an earlier one.
        with TARGET.app.state.sessions.begin() as session:
            _, token = tokens.create_token(session, name="fuzz", scope=Scope.admin)
        # positive_data_acceptance is left out: some valid-looking requests are refused with a 422 naming the
        # field for reasons no JSON schema can say (duration × rate < 1 sample, an alias no model carries yet).
        case.call_and_validate(
            headers={"Authorization": f"Bearer {token}"}, excluded_checks=[checks.positive_data_acceptance]
        )

    fuzz()
