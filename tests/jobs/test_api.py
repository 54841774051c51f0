"""Jobs over REST: listing, 404/409, and progress as Server-Sent Events that resume after a reconnect."""

from __future__ import annotations

import json

from burrowlab.jobs import service as jobs

from tests.conftest import wait_for
from tests.learning.test_api import finished_trials, train


def parse_sse(text: str) -> list[dict]:
    events = []
    for block in text.strip().split("\n\n"):
        fields = dict(line.split(": ", 1) for line in block.splitlines() if not line.startswith(":"))
        if fields:
            events.append({"id": int(fields["id"]), "event": fields["event"], "data": json.loads(fields["data"])})
    return events


def test_list_get_and_filter_jobs(client):
    finished_trials(client, count=3)
    accepted = train(client, epochs=2)
    job = wait_for(lambda: (j := client.get(f"/api/jobs/{accepted['job_id']}").json())["status"] == "succeeded" and j)
    assert job["kind"] == "train" and job["progress"] == 1.0 and len(job["metrics"]["train_loss"]) == 2
    assert [j["id"] for j in client.get("/api/jobs", params={"kind": "train"}).json()] == [job["id"]]
    assert client.get("/api/jobs", params={"status": "running"}).json() == []
    assert client.get("/api/jobs", params={"status": "exploded"}).status_code == 422
    assert client.get("/api/jobs/999").status_code == 404
    assert client.post("/api/jobs/999/cancel").status_code == 404
    response = client.post(f"/api/jobs/{job['id']}/cancel")
    assert response.status_code == 409 and "already finished" in response.json()["detail"]


def test_progress_arrives_as_server_sent_events_and_a_reconnect_resumes(client):
    finished_trials(client, count=3)
    accepted = train(client, epochs=4, hyperparameters={"patience": 100})
    with client.stream("GET", f"/api/jobs/{accepted['job_id']}/events") as response:
        assert response.headers["content-type"].startswith("text/event-stream")
        events = parse_sse("".join(response.iter_text()))
    assert events[-1]["event"] == "final" and events[-1]["data"]["status"] == "succeeded"
    progress = [e for e in events if e["event"] == "progress"]
    assert [e["id"] for e in progress] == list(range(1, len(progress) + 1))
    epochs = [e["data"]["metrics"]["epoch"] for e in progress if "epoch" in e["data"]["metrics"]]
    assert epochs == [1.0, 2.0, 3.0, 4.0]
    assert progress[0]["data"]["status"] == "queued" and progress[-1]["data"]["status"] == "succeeded"

    resume_from = progress[2]["id"]
    with client.stream(
        "GET", f"/api/jobs/{accepted['job_id']}/events", headers={"Last-Event-ID": str(resume_from)}
    ) as response:
        resumed = parse_sse("".join(response.iter_text()))
    assert [e["id"] for e in resumed if e["event"] == "progress"] == [e["id"] for e in progress[3:]]
    assert resumed[-1]["event"] == "final"
    assert client.get("/api/jobs/999/events").status_code == 404


def test_cancel_a_running_training_job(make_client):
    client = make_client()
    finished_trials(client, count=3)
    accepted = train(client, epochs=10_000, hyperparameters={"patience": 10_000})
    job_id = accepted["job_id"]
    wait_for(lambda: client.get(f"/api/jobs/{job_id}").json()["progress"] > 0, timeout_s=60)
    cancelled = client.post(f"/api/jobs/{job_id}/cancel").json()
    assert cancelled["cancel_requested"] is True
    job = wait_for(lambda: (j := client.get(f"/api/jobs/{job_id}").json())["status"] in jobs.JOB_FINISHED and j, 15)
    assert job["status"] == "cancelled"
    model = client.get(f"/api/models/{accepted['model_id']}").json()
    assert model["status"] == "cancelled"
    again = train(client, epochs=1)
    wait_for(lambda: client.get(f"/api/jobs/{again['job_id']}").json()["status"] == "succeeded", timeout_s=60)
