"""Plans over REST: requested as jobs, executed as trials, compared with what was measured."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest

from tests.conftest import wait_for, wait_until_finished
from tests.learning.test_api import finished_trials, train, wait_for_model

SMALL = {"lstm_hidden": 16, "conv_channels": 8}


@pytest.fixture
def champion(client) -> dict:
    finished_trials(client, count=3, duration_s=10)
    model = wait_for_model(client, train(client, epochs=3, hyperparameters=SMALL)["model_id"])
    assert client.post(f"/api/models/{model['id']}/alias", json={"alias": "champion"}).status_code == 200
    return model


def wait_for_plan(client, plan_id: int, timeout_s: float = 60) -> dict:
    return wait_for(lambda: (p := client.get(f"/api/plans/{plan_id}").json())["status"] != "planning" and p, timeout_s)


def test_a_plan_is_made_by_a_job_with_the_champion(client, champion):
    accepted = client.post("/api/plans", json={"target_height_cm": 20, "steps": 12, "seed": 3})
    assert accepted.status_code == 202
    plan = wait_for_plan(client, accepted.json()["plan_id"])
    assert plan["status"] == "ready" and plan["model_id"] == champion["id"] and plan["method"] == "paper_tnc"
    positions = np.array(plan["positions_deg"])
    assert positions.shape == (12, 10) and np.abs(positions).max() <= 120
    assert len(plan["predicted_height_cm"]) == 12 and plan["seconds"] > 0
    assert plan["final_objective_mean"] <= plan["start_objective_mean"]
    job = client.get(f"/api/jobs/{accepted.json()['job_id']}").json()
    assert job["kind"] == "plan" and job["status"] == "succeeded"
    assert [p["id"] for p in client.get("/api/plans").json()] == [plan["id"]]
    rows = list(csv.DictReader(io.StringIO(client.get(f"/api/plans/{plan['id']}.csv").text)))
    assert len(rows) == 12 and float(rows[5]["yaw_2"]) == pytest.approx(positions[5, 2])
    assert float(rows[-1]["predicted_height_mid_cm"]) == pytest.approx(plan["predicted_height_cm"][-1])


def test_execute_plays_the_plan_and_compares_predicted_with_measured(client, champion):
    plan_id = client.post("/api/plans", json={"target_height_cm": 20, "steps": 10, "rate_hz": 5}).json()["plan_id"]
    plan = wait_for_plan(client, plan_id)
    executed = client.post(f"/api/plans/{plan_id}/execute", json={"count": 2, "seed": 7})
    assert executed.status_code == 201
    trial_ids = executed.json()["trial_ids"]
    trials = wait_until_finished(client, trial_ids)
    for trial in trials:
        assert trial["strategy"] == "plan" and trial["plan_id"] == plan_id and trial["status"] == "succeeded"
        assert trial["n_samples"] == 10 and trial["rate_hz"] == 5
    samples = client.get(f"/api/trials/{trial_ids[0]}/samples").json()["samples"]
    commands = np.array(
        [
            [
                s[f"cmd_{m}"]
                for m in (
                    "yaw_0",
                    "yaw_1",
                    "yaw_2",
                    "yaw_3",
                    "yaw_4",
                    "pitch_0",
                    "pitch_1",
                    "pitch_2",
                    "pitch_3",
                    "pitch_4",
                )
            ]
            for s in samples
        ]
    )
    np.testing.assert_allclose(commands, plan["positions_deg"])
    detail = client.get(f"/api/plans/{plan_id}").json()
    assert [e["trial_id"] for e in detail["executions"]] == trial_ids
    execution = detail["executions"][0]
    assert execution["measured_height_cm"] == pytest.approx([s["height_mid_cm"] for s in samples])
    assert execution["final_error_cm"] == pytest.approx(
        execution["final_measured_cm"] - plan["predicted_height_cm"][-1]
    )
    assert execution["rmse_cm"] >= abs(execution["final_error_cm"]) / np.sqrt(10) - 1e-9
    assert client.get("/api/trials", params={"strategy": "plan"}).json()["total"] == 2


def test_a_burst_is_one_job(client, champion):
    requests = [{"target_height_cm": h, "steps": 8, "seed": i} for i, h in enumerate([15, 25, 35])]
    accepted = client.post("/api/plans/burst", json={"requests": requests})
    assert accepted.status_code == 202
    body = accepted.json()
    plans = [wait_for_plan(client, i) for i in body["plan_ids"]]
    assert all(p["status"] == "ready" and p["job_id"] == body["job_id"] for p in plans)
    assert [p["target_height_cm"] for p in plans] == [15, 25, 35]
    mixed = client.post("/api/plans/burst", json={"requests": [{"steps": 5}, {"steps": 6}]})
    assert mixed.status_code == 422 and "steps" in mixed.json()["detail"][0]["loc"]


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"target_height_cm": 0}, "target_height_cm"),
        ({"target_height_cm": 61}, "target_height_cm"),
        ({"target_height_cm": -4}, "target_height_cm"),
        ({"steps": 0}, "steps"),
        ({"steps": 1001}, "steps"),
        ({"method": "gradient_descent"}, "method"),
        ({"model_id": 999}, "model_id"),
        ({"perturb_scale": -1}, "perturb_scale"),
        ({"horizon": 3}, "horizon"),
    ],
)
def test_bad_plan_requests_are_422(client, champion, body, field):
    response = client.post("/api/plans", json=body)
    assert response.status_code == 422, response.text
    assert any(field in map(str, e["loc"]) for e in response.json()["detail"])
    assert client.get("/api/plans").json() == []


def test_without_a_trained_model_there_is_no_plan(client):
    response = client.post("/api/plans", json={})
    assert response.status_code == 422 and "champion" in response.json()["detail"][0]["msg"]
    finished_trials(client, count=2, duration_s=5)
    training = train(client, epochs=10_000, hyperparameters={"patience": 10_000})
    response = client.post("/api/plans", json={"model_id": training["model_id"]})
    assert response.status_code == 422 and "not trained" in response.json()["detail"][0]["msg"]
    client.post(f"/api/jobs/{training['job_id']}/cancel")


def test_a_plan_still_planning_cannot_be_executed_and_unknown_plans_are_404(client, champion):
    plan_id = client.post("/api/plans", json={"steps": 1000}).json()["plan_id"]
    response = client.post(f"/api/plans/{plan_id}/execute")
    assert response.status_code == 409
    assert client.get("/api/plans/999").status_code == 404
    assert client.post("/api/plans/999/execute").status_code == 404
    assert client.get("/api/plans/999.csv").status_code == 404
    client.post(f"/api/jobs/{client.get(f'/api/plans/{plan_id}').json()['job_id']}/cancel")


def test_served_plans_only_take_steps_the_servos_can_make(client, champion):
    plan_id = client.post("/api/plans", json={"steps": 6, "rate_hz": 100, "perturb_scale": 200}).json()["plan_id"]
    positions = np.array(wait_for_plan(client, plan_id)["positions_deg"])
    reach = 61 / 60 * 360 / 100  # degrees per period at 100 Hz
    assert np.abs(np.diff(np.vstack([np.zeros(10), positions]), axis=0)).max() <= reach + 1e-9
    assert client.post(f"/api/plans/{plan_id}/execute").status_code == 201


def test_an_unsafe_stored_plan_is_rejected_naming_step_and_motor(client, champion):
    from burrowlab.planning.models import PlanRecord

    plan_id = client.post("/api/plans", json={"steps": 3}).json()["plan_id"]
    wait_for_plan(client, plan_id)
    with client.app.state.sessions.begin() as session:  # as a plan made without the speed bound would be
        session.get(PlanRecord, plan_id).positions_deg = [[0.0] * 10, [150.0] + [0.0] * 9, [0.0] * 10]
    response = client.post(f"/api/plans/{plan_id}/execute")
    assert response.status_code == 422
    assert "step 1, motor yaw_0" in response.json()["detail"][0]["msg"]
    assert client.get("/api/trials", params={"strategy": "plan"}).json()["total"] == 0
