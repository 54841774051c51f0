"""A Dask worker killed under a job: the job fails saying so, or (if its kind is transient) runs once more; it is
never left ``running`` and never run twice in one attempt. Each test has its own cluster, since it kills a worker."""

from __future__ import annotations

import os
import signal

import dask
import pytest
from burrowlab.db import make_engine, make_sessionmaker
from burrowlab.jobs import service as jobs
from burrowlab.jobs.engine import JobEngine
from burrowlab.jobs.kinds import JobKind
from burrowlab.jobs.models import Job, JobEvent, JobStatus
from burrowlab.learning.service import make_train_kind
from burrowlab.planning.service import make_plan_kind
from sqlalchemy import select

from tests.conftest import wait_for, wait_until_finished
from tests.jobs import tasks

SUCCEEDED: dict[int, object] = {}


def victim(transient: bool) -> JobKind:
    return JobKind(
        name="victim",
        task=tasks.dies_on_first_attempt,
        prepare=lambda session, job: job.params["seconds"],
        on_success=lambda session, job, result: SUCCEEDED.__setitem__(job.id, result),
        retry_on_worker_loss=transient,
    )


@pytest.fixture
def sessions(data_dir):
    engine = make_engine(f"sqlite:///{data_dir / 'burrowlab.db'}")
    yield make_sessionmaker(engine)
    engine.dispose()


def run_and_kill_worker(sessions, engine: JobEngine) -> Job:
    with sessions.begin() as session:
        job_id = jobs.create_job(session, kind="victim", params={"seconds": 60}).id
    engine.submit(job_id)

    def worker_pid() -> int | None:
        with sessions() as session:
            step = session.get(Job, job_id).step or ""
        return int(step.split()[1]) if step.startswith("pid ") else None

    os.kill(wait_for(worker_pid, timeout_s=60), signal.SIGKILL)

    def ended() -> Job | None:
        with sessions() as session:
            job = session.get(Job, job_id)
            session.expunge(job)
        return job if job.status in (JobStatus.succeeded, JobStatus.failed, JobStatus.cancelled) else None

    return wait_for(ended, timeout_s=90)


def events_of(sessions, job_id) -> list[str]:
    with sessions() as session:
        return [e.step or "" for e in session.scalars(select(JobEvent).where(JobEvent.job_id == job_id))]


@pytest.mark.parametrize("transient", [False, True])
def test_a_killed_worker_fails_the_job_or_runs_a_transient_one_once_more(sessions, transient):
    engine = JobEngine(sessions=sessions, kinds={"victim": victim(transient)}, n_workers=1)
    engine.start()  # embedded cluster: its nanny starts a fresh worker after the kill
    try:
        job = run_and_kill_worker(sessions, engine)
    finally:
        engine.close()
    if transient:
        assert job.status == JobStatus.succeeded and job.attempts == 2
        assert SUCCEEDED[job.id] == {"attempt": 2}
        assert any(
            "the worker running it died" in step and "running it again" in step for step in events_of(sessions, job.id)
        )
    else:
        assert job.status == JobStatus.failed and job.attempts == 1
        assert "the worker running it died" in job.error
        assert job.id not in SUCCEEDED


def test_on_a_cluster_that_would_rerun_the_task_the_job_still_runs_once(sessions):
    """An external scheduler keeps Dask's default (run a task again when its worker dies); run_job's claim on the
    attempt refuses the second run, so the job fails instead of starting over in secret."""
    from distributed import LocalCluster

    with dask.config.set({"distributed.scheduler.allowed-failures": 3}):
        cluster = LocalCluster(
            n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0"
        )
    engine = JobEngine(sessions=sessions, kinds={"victim": victim(False)}, scheduler_address=cluster.scheduler_address)
    try:
        engine.start()
        job = run_and_kill_worker(sessions, engine)
    finally:
        engine.close()
        cluster.close()
    assert job.status == JobStatus.failed and "the worker running it died" in job.error
    assert sum(step.startswith("pid ") for step in events_of(sessions, job.id)) == 1  # the task body ran once


def test_training_is_not_transient_and_planning_is(tmp_path):
    assert make_train_kind(models_dir=tmp_path, torch_threads=1).retry_on_worker_loss is False
    assert make_plan_kind(torch_threads=1).retry_on_worker_loss is True


def test_a_worker_killed_during_training_fails_the_job_and_the_model(make_client):
    client = make_client(dask_scheduler=None, dask_workers=1)  # its own embedded cluster
    batch = client.post("/api/batches", json={"strategy": "random", "count": 4, "duration_s": 8, "rate_hz": 5})
    wait_until_finished(client, batch.json()["trial_ids"])
    accepted = client.post("/api/models", json={"epochs": 10000, "hyperparameters": {"patience": 10000}}).json()
    job_url = f"/api/jobs/{accepted['job_id']}"
    wait_for(lambda: client.get(job_url).json()["progress"] > 0, timeout_s=60)
    engine = client.app.state.engine
    for pid in engine.client.run(os.getpid).values():
        os.kill(pid, signal.SIGKILL)
    job = wait_for(lambda: (j := client.get(job_url).json())["status"] != "running" and j, timeout_s=60)
    assert job["status"] == "failed" and "the worker running it died" in job["error"]
    assert client.get(f"/api/models/{accepted['model_id']}").json()["status"] == "failed"
