"""Training over REST and the model registry."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from tests.conftest import wait_for, wait_until_finished


def finished_trials(client, count: int = 4, duration_s: float = 10, strategy: str = "sinusoid", seed: int = 0):
    response = client.post(
        "/api/batches",
        json={"strategy": strategy, "count": count, "seed": seed, "duration_s": duration_s, "params": {}},
    )
    assert response.status_code == 201, response.text
    return wait_until_finished(client, response.json()["trial_ids"])


def train(client, **body) -> dict:
    response = client.post("/api/models", json=body)
    assert response.status_code == 202, response.text
    return response.json()


def wait_for_model(client, model_id: int, timeout_s: float = 120) -> dict:
    return wait_for(
        lambda: (m := client.get(f"/api/models/{model_id}").json())["status"] != "training" and m, timeout_s
    )


def test_train_a_model_and_find_it_in_the_registry(client, data_dir):
    trials = finished_trials(client, count=4)
    accepted = train(client, epochs=3, seed=1, hyperparameters={"lstm_hidden": 16, "conv_channels": 8})
    model = wait_for_model(client, accepted["model_id"])
    assert model["status"] == "ready" and model["job_id"] == accepted["job_id"]
    assert model["n_trials"] == 4 and model["n_samples"] == sum(t["n_samples"] for t in trials)
    assert sorted(model["trial_ids"]) == [t["id"] for t in trials]
    assert len(model["validation_trial_ids"]) == 1 and set(model["validation_trial_ids"]) <= set(model["trial_ids"])
    assert model["hyperparameters"]["lstm_hidden"] == 16 and model["epochs"] == 3 and model["epochs_run"] == 3
    assert model["validation_rmse_cm"] > 0 and model["per_strategy_rmse_cm"].keys() == {"sinusoid"}
    assert len(model["training_curve"]["val_loss"]) == 3
    assert len(model["dataset_digest"]) == 64 and model["code_version"].startswith("0.1.0")
    weights = data_dir / "models" / f"model-{model['id']}.pt"
    assert hashlib.sha256(weights.read_bytes()).hexdigest() == model["weights_sha256"]
    assert [m["id"] for m in client.get("/api/models").json()] == [model["id"]]


def test_same_trials_same_digest_other_trials_other_digest(client):
    finished_trials(client, count=2)
    a = wait_for_model(client, train(client, epochs=1)["model_id"])
    b = wait_for_model(client, train(client, epochs=1)["model_id"])
    assert a["dataset_digest"] == b["dataset_digest"]
    finished_trials(client, count=1, seed=50)
    c = wait_for_model(client, train(client, epochs=1)["model_id"])
    assert c["dataset_digest"] != a["dataset_digest"] and c["n_trials"] == 3


def test_trial_filter_by_batch_and_strategy(client):
    finished_trials(client, count=2, strategy="random")
    sinusoids = finished_trials(client, count=3, strategy="sinusoid")
    accepted = train(client, epochs=1, trial_filter={"strategies": ["sinusoid"]})
    model = wait_for_model(client, accepted["model_id"])
    assert sorted(model["trial_ids"]) == [t["id"] for t in sinusoids]
    batch_id = sinusoids[0]["batch_id"]
    model = wait_for_model(client, train(client, epochs=1, trial_filter={"batch_ids": [batch_id]})["model_id"])
    assert model["n_trials"] == 3


def test_aliases_move_and_delete_removes_row_and_file(client, data_dir):
    finished_trials(client, count=2)
    first = wait_for_model(client, train(client, epochs=1)["model_id"])
    second = wait_for_model(client, train(client, epochs=1)["model_id"])
    assert client.post(f"/api/models/{first['id']}/alias", json={"alias": "champion"}).json()["aliases"] == ["champion"]
    assert client.get("/api/models/aliases/champion").json()["id"] == first["id"]
    client.post(f"/api/models/{second['id']}/alias", json={"alias": "champion"})
    assert client.get("/api/models/aliases/champion").json()["id"] == second["id"]
    assert client.get(f"/api/models/{first['id']}").json()["aliases"] == []
    weights = Path(data_dir / "models" / f"model-{second['id']}.pt")
    assert weights.exists()
    assert client.delete(f"/api/models/{second['id']}").status_code == 204
    assert not weights.exists()
    assert client.get(f"/api/models/{second['id']}").status_code == 404
    assert client.get("/api/models/aliases/champion").status_code == 404
    assert client.delete(f"/api/models/{second['id']}").status_code == 404


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"epochs": 0}, "epochs"),
        ({"epochs": 10_001}, "epochs"),
        ({"epochs": -5}, "epochs"),
        ({"hyperparameters": {"lstm_size": 3}}, "lstm_size"),
        ({"hyperparameters": {"dropout": 1.5}}, "dropout"),
        ({"hyperparameters": {"learning_rate": 0}}, "learning_rate"),
        ({"trial_filter": {"strategies": ["plan9"]}}, "strategies"),
        ({"trial_filter": {"batch_ids": [999]}}, "trial_filter"),
        ({"trial_filter": {"batch_ids": []}}, "trial_filter"),
        ({"trial_filter": {"strategies": []}}, "trial_filter"),
        ({"trial_filter": {"trials": [1]}}, "trials"),
        ({"seed": -1}, "seed"),
        ({"colour": "blue"}, "colour"),
    ],
)
def test_bad_training_requests_are_422_naming_the_field(client, body, field):
    finished_trials(client, count=2, duration_s=2)
    response = client.post("/api/models", json=body)
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    assert any(field in map(str, e["loc"]) for e in detail), detail
    assert client.get("/api/models").json() == [] and client.get("/api/jobs").json() == []


def test_with_no_trials_at_all_nothing_matches(client):
    response = client.post("/api/models", json={"epochs": 1})
    assert response.status_code == 422
    assert "no trials match" in response.json()["detail"][0]["msg"]


def test_unknown_models_are_404_and_a_training_model_refuses_alias_and_delete(client):
    assert client.get("/api/models/5").status_code == 404
    assert client.post("/api/models/5/alias", json={"alias": "champion"}).status_code == 404
    finished_trials(client, count=2, duration_s=5)
    accepted = train(client, epochs=10_000, hyperparameters={"patience": 10_000})
    model_id = accepted["model_id"]
    assert client.post(f"/api/models/{model_id}/alias", json={"alias": "champion"}).status_code == 409
    assert client.delete(f"/api/models/{model_id}").status_code == 409
    assert client.post(f"/api/models/{model_id}/alias", json={"alias": "Bad Name"}).status_code == 422
    client.post(f"/api/jobs/{accepted['job_id']}/cancel")
    assert wait_for_model(client, model_id)["status"] == "cancelled"
