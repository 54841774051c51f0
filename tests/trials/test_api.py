"""The REST contract of batches, trials, samples, datasets and the queue, on the instant simulator."""

import csv
import io
import math

import pytest
from burrowlab.trials.columns import CSV_COLUMNS

from tests.conftest import wait_until_finished


def post_batch(client, **body):
    response = client.post("/api/batches", json=body)
    assert response.status_code == 201, response.text
    return response.json()


def stored_counts(client) -> tuple[int, int]:
    return len(client.get("/api/batches").json()), client.get("/api/trials").json()["total"]


def test_health(client):
    body = client.get("/api/health").json()
    assert body["status"] == "ok" and body["robot"] == "sim"


def test_openapi_is_published(client):
    assert client.get("/docs").status_code == 200
    paths = client.get("/openapi.json").json()["paths"]
    for path in ["/api/batches", "/api/trials/{trial_id}/samples.csv", "/api/datasets/samples.csv", "/api/queue"]:
        assert path in paths


@pytest.mark.parametrize(
    ("strategy", "params", "expected"),
    [
        ("random", {}, {"sigma_deg": 50.0}),
        ("sinusoid", {"amplitude_deg": 45}, {"amplitude_deg": 45.0, "frequency_hz": 0.2, "pitch_sigma_deg": 0.0}),
        (
            "epsilon_greedy",
            {"epsilon": 0.2},
            {"epsilon": 0.2, "sigma_deg": 15.0, "amplitude_deg": 30.0, "frequency_hz": 0.2},
        ),
    ],
)
def test_a_batch_runs_to_completion(client, strategy, params, expected):
    batch = post_batch(client, strategy=strategy, count=3, seed=40, duration_s=60, rate_hz=2.53, params=params)
    assert batch["params"] == expected and len(batch["trial_ids"]) == 3
    trials = wait_until_finished(client, batch["trial_ids"])
    assert [t["seed"] for t in trials] == [40, 41, 42]
    for trial in trials:
        assert trial["status"] == "succeeded" and trial["exit_reason"] == "completed"
        assert trial["n_samples"] == 152 and trial["strategy"] == strategy and trial["params"] == expected
        assert trial["calibration_id"] == 1 and trial["robot"] == "sim"
        assert 0 < trial["min_height_cm"] <= trial["final_height_cm"] < 62
        assert trial["started_at"] <= trial["finished_at"]
    samples = client.get(f"/api/trials/{trials[0]['id']}/samples").json()["samples"]
    assert [s["seq"] for s in samples] == list(range(152))
    assert samples[-1]["height_mid_cm"] == pytest.approx(trials[0]["final_height_cm"])
    assert min(s["height_mid_cm"] for s in samples) == pytest.approx(trials[0]["min_height_cm"])
    assert samples[10]["t_s"] == pytest.approx(10 / 2.53)
    done = client.get(f"/api/batches/{batch['id']}").json()
    assert done["status_counts"]["succeeded"] == 3


def test_stored_sinusoid_commands_follow_the_formula_at_the_recorded_times(client):
    amplitude, frequency = 50.0, 0.25
    batch = post_batch(
        client, strategy="sinusoid", duration_s=20, params={"amplitude_deg": amplitude, "frequency_hz": frequency}
    )
    wait_until_finished(client, batch["trial_ids"])
    samples = client.get(f"/api/trials/{batch['trial_ids'][0]}/samples").json()["samples"]
    for sample in samples:
        for i in range(5):
            expected = amplitude * math.sin(2 * math.pi * frequency * sample["t_s"] + i / (5 * frequency))
            assert sample[f"cmd_yaw_{i}"] == pytest.approx(expected, abs=1e-9)
            assert sample[f"cmd_pitch_{i}"] == 0.0


def test_samples_are_reproducible_per_seed(client):
    first = post_batch(client, strategy="random", count=1, seed=7, duration_s=5)
    again = post_batch(client, strategy="random", count=1, seed=7, duration_s=5)
    ids = first["trial_ids"] + again["trial_ids"]
    wait_until_finished(client, ids)
    a, b = (client.get(f"/api/trials/{i}/samples").json()["samples"] for i in ids)
    assert a == b


def test_the_paper_preset_queues_270_trials(client):
    client.post("/api/queue/pause")
    batch = post_batch(client, preset="paper", seed=100, duration_s=60)
    assert batch["count"] == 270 and batch["preset"] == "paper" and batch["strategy"] is None
    assert batch["trial_ids"] == list(range(batch["trial_ids"][0], batch["trial_ids"][0] + 270))
    by_strategy = {
        s: client.get("/api/trials", params={"batch_id": batch["id"], "strategy": s, "limit": 1}).json()["total"]
        for s in ("epsilon_greedy", "sinusoid", "random")
    }
    assert by_strategy == {"epsilon_greedy": 180, "sinusoid": 60, "random": 30}
    last = client.get(f"/api/trials/{batch['trial_ids'][-1]}").json()
    assert last["seed"] == 369
    cancelled = client.post(f"/api/batches/{batch['id']}/cancel").json()
    assert len(cancelled["dropped_trial_ids"]) == 270


BAD_BATCHES = [
    ({"strategy": "walk"}, "strategy"),
    ({}, "strategy"),
    ({"strategy": "random", "count": 0}, "count"),
    ({"strategy": "random", "count": 1001}, "count"),
    ({"strategy": "epsilon_greedy", "params": {"epsilon": 1.5}}, "epsilon"),
    ({"strategy": "epsilon_greedy", "params": {"epsilon": -0.1}}, "epsilon"),
    ({"strategy": "random", "params": {"sigma_deg": -1}}, "sigma_deg"),
    ({"strategy": "sinusoid", "params": {"amplitude_deg": -5}}, "amplitude_deg"),
    ({"strategy": "sinusoid", "params": {"frequency_hz": 0}}, "frequency_hz"),
    ({"strategy": "random", "seed": -1}, "seed"),
    ({"strategy": "random", "rate_hz": 0}, "rate_hz"),
    ({"strategy": "random", "rate_hz": 100.5}, "rate_hz"),
    ({"strategy": "random", "duration_s": 0}, "duration_s"),
    ({"strategy": "random", "duration_s": 601}, "duration_s"),
    ({"strategy": "random", "duration_s": -3}, "duration_s"),
    ({"strategy": "random", "colour": "red"}, "colour"),
    ({"strategy": "random", "params": {"sigma": 3}}, "sigma"),
    ({"strategy": "sinusoid", "params": {"amplitude_deg": 30, "epsilon": 0.1}}, "epsilon"),
    ({"preset": "paper", "count": 5}, "count"),
    ({"preset": "everything"}, "preset"),
    ({"strategy": "random", "count": "many"}, "count"),
    ({"strategy": "random", "seed": 2**32}, "seed"),
    ({"strategy": "random", "duration_s": 1, "rate_hz": 0.5}, "random"),  # not even one sample period
]


@pytest.mark.parametrize(("body", "field"), BAD_BATCHES)
def test_bad_batches_are_422_naming_the_field_and_store_nothing(client, body, field):
    post_batch(client, strategy="random", count=2, duration_s=1)
    before = stored_counts(client)
    response = client.post("/api/batches", json=body)
    assert response.status_code == 422, response.text
    errors = response.json()["detail"]
    assert any(field in map(str, e["loc"]) for e in errors), errors
    assert stored_counts(client) == before


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ('{"strategy": "sinusoid", "params": {"amplitude_deg": NaN}}', "amplitude_deg"),
        ('{"strategy": "random", "rate_hz": NaN}', "rate_hz"),
        ('{"strategy": "random", "duration_s": Infinity}', "duration_s"),
        ('{"strategy": "epsilon_greedy", "params": {"epsilon": -Infinity}}', "epsilon"),
    ],
)
def test_nan_and_infinity_are_refused(client, body, field):
    response = client.post("/api/batches", content=body, headers={"content-type": "application/json"})
    assert response.status_code == 422
    assert any(field in e["loc"] for e in response.json()["detail"])
    assert stored_counts(client) == (0, 0)


def test_a_whole_batch_is_validated_before_any_is_queued(client):
    response = client.post("/api/batches", json={"strategy": "random", "count": 1000, "params": {"sigma_deg": "x"}})
    assert response.status_code == 422
    assert stored_counts(client) == (0, 0)


@pytest.mark.parametrize(
    "path",
    [
        "/api/batches/999",
        "/api/trials/999",
        "/api/trials/999/samples",
        "/api/trials/999/samples.csv",
        "/api/datasets/samples.csv?batch_id=999",
    ],
)
def test_unknown_ids_are_404(client, path):
    response = client.get(path)
    assert response.status_code == 404
    assert "999" in response.json()["detail"]


@pytest.mark.parametrize(
    ("path", "param"),
    [
        ("/api/trials/99999999999999999999", "trial_id"),
        ("/api/trials/0", "trial_id"),
        ("/api/batches/-4", "batch_id"),
        ("/api/trials?batch_id=99999999999999999999", "batch_id"),
        ("/api/trials?offset=99999999999999999999", "offset"),
        ("/api/trials/1/samples?limit=0", "limit"),
        ("/api/datasets/samples.csv?trial_ids=99999999999999999999", "trial_ids"),
        ("/api/datasets/samples.csv?trial_ids=-3", "trial_ids"),
    ],
)
def test_impossible_ids_and_offsets_are_422_naming_the_parameter(client, path, param):
    response = client.get(path)
    assert response.status_code == 422
    assert param in response.json()["detail"][0]["loc"]


def test_cancel_unknown_batch_is_404(client):
    assert client.post("/api/batches/999/cancel").status_code == 404


def test_cancel_drops_queued_trials_only(client):
    client.post("/api/queue/pause")
    keep = post_batch(client, strategy="random", count=2, duration_s=2)
    drop = post_batch(client, strategy="sinusoid", count=4, duration_s=2)
    cancelled = client.post(f"/api/batches/{drop['id']}/cancel").json()
    assert cancelled["dropped_trial_ids"] == drop["trial_ids"]
    assert cancelled["status_counts"]["aborted"] == 4
    client.post("/api/queue/resume")
    kept = wait_until_finished(client, keep["trial_ids"])
    assert all(t["status"] == "succeeded" for t in kept)
    dropped = [client.get(f"/api/trials/{i}").json() for i in drop["trial_ids"]]
    assert all(t["status"] == "aborted" and t["n_samples"] == 0 and "cancel" in t["exit_reason"] for t in dropped)
    assert client.post(f"/api/batches/{drop['id']}/cancel").json()["dropped_trial_ids"] == []


def test_trial_filters_and_paging(client):
    a = post_batch(client, strategy="random", count=3, duration_s=1)
    b = post_batch(client, strategy="sinusoid", count=2, duration_s=1)
    wait_until_finished(client, a["trial_ids"] + b["trial_ids"])
    assert client.get("/api/trials", params={"batch_id": a["id"]}).json()["total"] == 3
    assert [t["id"] for t in client.get("/api/trials", params={"strategy": "sinusoid"}).json()["items"]] == b[
        "trial_ids"
    ]
    assert client.get("/api/trials", params={"status": "succeeded"}).json()["total"] == 5
    assert client.get("/api/trials", params={"status": "queued"}).json()["total"] == 0
    page = client.get("/api/trials", params={"limit": 2, "offset": 2}).json()
    assert [t["id"] for t in page["items"]] == [a["trial_ids"][2], b["trial_ids"][0]] and page["total"] == 5
    assert client.get("/api/trials", params={"strategy": "hop"}).status_code == 422
    assert client.get("/api/trials", params={"status": "done"}).status_code == 422
    assert client.get("/api/trials", params={"limit": 0}).status_code == 422


def read_csv(response) -> list[dict]:
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/csv")
    return list(csv.DictReader(io.StringIO(response.text)))


def test_trial_csv_matches_the_stored_samples(client):
    batch = post_batch(client, strategy="epsilon_greedy", count=1, seed=9, duration_s=10)
    (trial,) = wait_until_finished(client, batch["trial_ids"])
    response = client.get(f"/api/trials/{trial['id']}/samples.csv")
    assert response.text.splitlines()[0].split(",") == list(CSV_COLUMNS)
    rows = read_csv(response)
    samples = client.get(f"/api/trials/{trial['id']}/samples").json()["samples"]
    assert len(rows) == len(samples) == trial["n_samples"] == 25
    for row, sample in zip(rows, samples, strict=True):
        assert row["trial_id"] == str(trial["id"]) and row["strategy"] == "epsilon_greedy" and row["seed"] == "9"
        for name, value in sample.items():
            if value is None:  # servo health: blank on the simulator
                assert row[name] == ""
            else:
                assert float(row[name]) == pytest.approx(value, rel=1e-12)
        norm = math.sqrt(sum(float(row[f"b_mid_{a}"]) ** 2 for a in "xyz"))
        assert float(row["height_mid_cm"]) == pytest.approx(8333.0 / norm)
        assert abs(float(row["pos_yaw_0"])) <= 120


def test_dataset_csv_filters(client):
    a = post_batch(client, strategy="random", count=2, duration_s=2)
    b = post_batch(client, strategy="sinusoid", count=2, duration_s=2)
    wait_until_finished(client, a["trial_ids"] + b["trial_ids"])
    per_trial = 5  # 2 s at 2.53 Hz
    everything = read_csv(client.get("/api/datasets/samples.csv"))
    assert len(everything) == 4 * per_trial
    by_batch = read_csv(client.get("/api/datasets/samples.csv", params={"batch_id": b["id"]}))
    assert {r["trial_id"] for r in by_batch} == set(map(str, b["trial_ids"]))
    by_strategy = read_csv(client.get("/api/datasets/samples.csv", params={"strategy": "random"}))
    assert {r["strategy"] for r in by_strategy} == {"random"} and len(by_strategy) == 2 * per_trial
    ids = f"{a['trial_ids'][0]},{b['trial_ids'][1]}"
    picked = read_csv(client.get(f"/api/datasets/samples.csv?trial_ids={ids}"))
    assert [r["trial_id"] for r in picked[::per_trial]] == [str(a["trial_ids"][0]), str(b["trial_ids"][1])]
    repeated = read_csv(
        client.get(f"/api/datasets/samples.csv?trial_ids={a['trial_ids'][0]}&trial_ids={b['trial_ids'][1]}")
    )
    assert repeated == picked
    none = client.get("/api/datasets/samples.csv", params={"batch_id": a["id"], "strategy": "sinusoid"})
    assert read_csv(none) == [] and none.text.strip() == ",".join(CSV_COLUMNS)
    bad = client.get("/api/datasets/samples.csv", params={"trial_ids": "1,two"})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["query", "trial_ids"]
    assert client.get("/api/datasets/samples.csv", params={"strategy": "x"}).status_code == 422


def test_strategies_publish_their_parameter_schemas(client):
    strategies = {s["name"]: s for s in client.get("/api/strategies").json()}
    assert set(strategies) == {"random", "sinusoid", "epsilon_greedy"}
    eps = strategies["epsilon_greedy"]
    assert eps["defaults"]["epsilon"] == 0.5
    assert eps["params_schema"]["properties"]["epsilon"]["maximum"] == 1.0


def test_restart_with_the_same_data_dir_keeps_everything(make_client):
    first = make_client()
    batch = post_batch(first, strategy="sinusoid", count=2, duration_s=5)
    trials = wait_until_finished(first, batch["trial_ids"])
    csv_before = first.get("/api/datasets/samples.csv").text
    first.__exit__(None, None, None)
    second = make_client()
    assert [second.get(f"/api/trials/{t['id']}").json() for t in trials] == trials
    assert second.get("/api/datasets/samples.csv").text == csv_before
    assert second.get(f"/api/batches/{batch['id']}").json()["status_counts"]["succeeded"] == 2
