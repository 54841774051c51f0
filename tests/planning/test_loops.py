"""The learning loop: rounds of plan → execute → retrain, each visible as jobs and trials."""

from __future__ import annotations

import pytest
from burrowlab.planning.loops import hit

from tests.conftest import wait_for
from tests.planning.test_api import champion  # noqa: F401  (fixture)


def wait_for_loop(client, loop_id: int, timeout_s: float = 120) -> dict:
    return wait_for(lambda: (lp := client.get(f"/api/loops/{loop_id}").json())["status"] != "running" and lp, timeout_s)


def test_rounds_plan_execute_and_retrain(client, champion):  # noqa: F811
    response = client.post(
        "/api/loops",
        json={"target_height_cm": 40, "rounds": 2, "executions_per_round": 2, "steps": 10, "epochs": 2, "seed": 3},
    )
    assert response.status_code == 201, response.text
    loop = wait_for_loop(client, response.json()["id"])
    assert loop["status"] == "succeeded" and loop["phase"] == "done" and loop["current_round"] == 2
    first, second = loop["history"]
    assert first["model_id"] == champion["id"] and second["model_id"] == first["retrained_model_id"]
    assert loop["model_id"] == second["retrained_model_id"]
    for entry in loop["history"]:
        assert len(entry["trial_ids"]) == 2 and 0.0 <= entry["hit_rate"] <= 1.0 and entry["model_rmse_cm"] >= 0
        plan = client.get(f"/api/plans/{entry['plan_id']}").json()
        assert [e["trial_id"] for e in plan["executions"]] == entry["trial_ids"]
        retrained = client.get(f"/api/models/{entry['retrained_model_id']}").json()
        assert set(entry["trial_ids"]) <= set(retrained["trial_ids"])  # retrained on the executions too
    kinds = [j["kind"] for j in client.get("/api/jobs").json()]
    assert kinds.count("plan") == 2 and kinds.count("train") == 3
    assert client.get("/api/trials", params={"strategy": "plan"}).json()["total"] == 4
    assert client.post(f"/api/loops/{loop['id']}/cancel").status_code == 409


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"target_height_cm": 0}, "target_height_cm"),
        ({"target_height_cm": 61}, "target_height_cm"),
        ({"rounds": 0}, "rounds"),
        ({"executions_per_round": 0}, "executions_per_round"),
        ({"steps": 1001}, "steps"),
        ({"model_id": 99}, "model_id"),
        ({"colour": 1}, "colour"),
    ],
)
def test_bad_loops_are_422(client, champion, body, field):  # noqa: F811
    response = client.post("/api/loops", json=body)
    assert response.status_code == 422
    assert any(field in map(str, e["loc"]) for e in response.json()["detail"])
    assert client.get("/api/loops").json() == []


def test_a_loop_can_be_cancelled_and_unknown_loops_are_404(client, champion):  # noqa: F811
    loop = client.post("/api/loops", json={"rounds": 5, "steps": 1000, "epochs": 2}).json()
    cancelled = client.post(f"/api/loops/{loop['id']}/cancel").json()
    assert cancelled["status"] == "cancelled"
    assert client.get("/api/loops/999").status_code == 404
    assert client.post("/api/loops/999/cancel").status_code == 404
    for job in (
        client.get("/api/jobs", params={"status": "running"}).json()
        + client.get("/api/jobs", params={"status": "queued"}).json()
    ):
        client.post(f"/api/jobs/{job['id']}/cancel")


def test_a_hit_reaches_the_target_within_a_centimetre():
    assert hit(15.9, 15.0) and hit(10.0, 15.0) and not hit(16.1, 15.0) and not hit(None, 15.0)
