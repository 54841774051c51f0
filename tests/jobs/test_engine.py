"""The job engine against a real Dask cluster: lifecycle, failure, cancel (cooperative and forced), restart."""

from __future__ import annotations

import pytest
from burrowlab.db import make_engine, make_sessionmaker
from burrowlab.jobs import service as jobs
from burrowlab.jobs.engine import JobEngine
from burrowlab.jobs.kinds import JobKind
from burrowlab.jobs.models import Job, JobEvent, JobStatus
from sqlalchemy import select

from tests.conftest import wait_for
from tests.jobs import tasks

RESULTS: dict[int, object] = {}
FAILURES: dict[int, str] = {}


def kind(name, task):
    return JobKind(
        name=name,
        task=task,
        prepare=lambda session, job: job.params.get("payload"),
        on_success=lambda session, job, result: RESULTS.__setitem__(job.id, result),
        on_failure=lambda session, job, status: FAILURES.__setitem__(job.id, str(status)),
    )


KINDS = {
    "quick": kind("quick", tasks.quick),
    "fails": kind("fails", tasks.fails),
    "cooperative": kind("cooperative", tasks.cooperative),
    "stubborn": kind("stubborn", tasks.stubborn),
}


@pytest.fixture
def sessions(data_dir):
    engine = make_engine(f"sqlite:///{data_dir / 'burrowlab.db'}")
    yield make_sessionmaker(engine)
    engine.dispose()


@pytest.fixture
def make_engine_(sessions, dask_cluster):
    engines = []

    def make(**overrides) -> JobEngine:
        engine = JobEngine(
            sessions=sessions, kinds=KINDS, scheduler_address=dask_cluster, cancel_grace_s=1.5, **overrides
        )
        engine.start()
        engines.append(engine)
        return engine

    yield make
    for engine in engines:
        engine.close()


def new_job(sessions, kind_name, payload=None, **params) -> int:
    with sessions.begin() as session:
        return jobs.create_job(session, kind=kind_name, params={"payload": payload, **params}).id


def job_of(sessions, job_id) -> Job:
    with sessions() as session:
        return session.get(Job, job_id)


def finished(sessions, job_id):
    def check():
        job = job_of(sessions, job_id)
        return job if job.status in (JobStatus.succeeded, JobStatus.failed, JobStatus.cancelled) else None

    return check


def test_a_job_runs_queued_running_succeeded_and_its_result_is_stored(sessions, make_engine_):
    engine = make_engine_()
    job_id = new_job(sessions, "quick", payload=[1, 2])
    engine.submit(job_id)
    job = wait_for(finished(sessions, job_id), timeout_s=60)
    assert job.status == JobStatus.succeeded and job.progress == 1.0 and job.error is None
    assert RESULTS[job_id] == {"echo": [1, 2]}
    assert job.metrics == {"value": [0.0, 1.0, 2.0]} and job.attempts == 1
    assert job.engine_key.startswith(engine.instance)
    with sessions() as session:
        events = session.scalars(select(JobEvent).where(JobEvent.job_id == job_id).order_by(JobEvent.seq)).all()
    assert [e.seq for e in events] == list(range(1, len(events) + 1))
    statuses = [e.status for e in events]
    assert statuses[0] == "queued" and statuses[1] == "running" and statuses[-1] == "succeeded"
    assert [e.progress for e in events if e.metrics] == pytest.approx([1 / 3, 2 / 3, 1.0])


def test_a_failing_task_ends_failed_with_its_error(sessions, make_engine_):
    engine = make_engine_()
    job_id = new_job(sessions, "fails", payload="xyz")
    engine.submit(job_id)
    job = wait_for(finished(sessions, job_id), timeout_s=60)
    assert job.status == JobStatus.failed
    assert "ValueError" in job.error and "xyz" in job.error
    assert FAILURES[job_id] == "failed"


def test_cooperative_cancel_ends_cancelled_and_the_worker_stays_usable(sessions, make_engine_):
    engine = make_engine_()
    job_id = new_job(sessions, "cooperative", payload=60)
    engine.submit(job_id)
    wait_for(lambda: job_of(sessions, job_id).status == JobStatus.running, timeout_s=60)
    with sessions.begin() as session:
        jobs.request_cancel(session, job_id=job_id)
    engine.cancel(job_id, started=True)
    job = wait_for(finished(sessions, job_id), timeout_s=10)
    assert job.status == JobStatus.cancelled and job.error == "cancelled"
    after = new_job(sessions, "quick", payload="next")
    engine.submit(after)
    assert wait_for(finished(sessions, after), timeout_s=60).status == JobStatus.succeeded


def test_a_task_that_ignores_its_flag_is_cancelled_by_force(sessions, make_engine_):
    engine = make_engine_()
    job_id = new_job(sessions, "stubborn", payload=120)
    engine.submit(job_id)
    wait_for(lambda: job_of(sessions, job_id).status == JobStatus.running, timeout_s=60)
    with sessions.begin() as session:
        jobs.request_cancel(session, job_id=job_id)
    engine.cancel(job_id, started=True)
    job = wait_for(finished(sessions, job_id), timeout_s=30)
    assert job.status == JobStatus.cancelled and "force" in job.error
    after = new_job(sessions, "quick", payload="after restart")
    engine.submit(after)
    assert wait_for(finished(sessions, after), timeout_s=90).status == JobStatus.succeeded


def test_cancelling_a_queued_job_cancels_it_at_once_and_finished_jobs_refuse(sessions):
    job_id = new_job(sessions, "quick")
    with sessions.begin() as session:
        job = jobs.request_cancel(session, job_id=job_id)
        assert job.status == JobStatus.cancelled
    with sessions.begin() as session, pytest.raises(jobs.JobFinished):
        jobs.request_cancel(session, job_id=job_id)


def test_a_job_is_never_submitted_twice(sessions, make_engine_):
    engine = make_engine_()
    job_id = new_job(sessions, "cooperative", payload=1.0)
    engine.submit(job_id)
    engine.submit(job_id)
    job = wait_for(finished(sessions, job_id), timeout_s=60)
    assert job.attempts == 1 and job.status == JobStatus.succeeded


def test_restart_fails_running_jobs_and_resubmits_queued_ones(sessions, make_engine_):
    interrupted = new_job(sessions, "quick")
    again = new_job(sessions, "quick", payload="again", resubmit_on_restart=True)
    waiting = new_job(sessions, "quick", payload="waiting")
    with sessions.begin() as session:
        for job_id in (interrupted, again):
            job = session.get(Job, job_id)
            job.status, job.attempts, job.engine_key = JobStatus.running, 1, f"burrowlab-old-job-{job_id}-1"
    make_engine_()
    first = job_of(sessions, interrupted)
    assert first.status == JobStatus.failed and first.error == "interrupted by restart"
    assert wait_for(finished(sessions, waiting), timeout_s=60).status == JobStatus.succeeded
    rerun = wait_for(finished(sessions, again), timeout_s=60)
    assert rerun.status == JobStatus.succeeded and rerun.attempts == 2 and RESULTS[again] == {"echo": "again"}
