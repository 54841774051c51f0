"""Job rows: the rules of their states. Only the API process calls these (workers never touch the database)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from burrowlab.errors import Conflict, NotFound
from burrowlab.jobs.models import JOB_FINISHED, Job, JobEvent, JobStatus

__all__ = ["JOB_FINISHED"]
from burrowlab.timeutil import utcnow

INTERRUPTED_REASON = "interrupted by restart"


class JobNotFound(NotFound):
    def __init__(self, job_id: int) -> None:
        super().__init__(f"job {job_id} not found")


class JobFinished(Conflict):
    def __init__(self, job: Job) -> None:
        super().__init__(f"job {job.id} has already finished ({job.status})")


def create_job(session: Session, *, kind: str, params: dict[str, Any]) -> Job:
    job = Job(kind=kind, params=params, status=JobStatus.queued, metrics={}, progress=0.0)
    session.add(job)
    session.flush()
    add_event(session, job)
    return job


def get_job(session: Session, *, job_id: int) -> Job:
    job = session.get(Job, job_id)
    if job is None:
        raise JobNotFound(job_id)
    return job


def list_jobs(
    session: Session, *, kind: str | None = None, status: JobStatus | None = None, limit: int = 100, offset: int = 0
) -> Sequence[Job]:
    query = select(Job)
    if kind is not None:
        query = query.where(Job.kind == kind)
    if status is not None:
        query = query.where(Job.status == status)
    return session.scalars(query.order_by(Job.id.desc()).limit(limit).offset(offset)).all()


def add_event(session: Session, job: Job, metrics: dict[str, float] | None = None) -> None:
    job.n_events += 1
    session.add(
        JobEvent(
            job_id=job.id,
            seq=job.n_events,
            status=str(job.status),
            progress=job.progress,
            step=job.step,
            metrics=metrics or {},
        )
    )
    session.flush()


def events_after(session: Session, *, job_id: int, after: int) -> Sequence[JobEvent]:
    return session.scalars(
        select(JobEvent).where(JobEvent.job_id == job_id, JobEvent.seq > after).order_by(JobEvent.seq)
    ).all()


def mark_submitted(session: Session, job: Job, *, engine_key: str) -> None:
    job.attempts += 1
    job.engine_key = engine_key
    session.flush()


def mark_running(session: Session, job: Job) -> None:
    if job.status != JobStatus.queued:
        return
    job.status = JobStatus.running
    job.started_at = utcnow()
    job.step = "started"
    add_event(session, job)


def record_progress(
    session: Session, job: Job, *, progress: float, step: str | None, metrics: dict[str, float]
) -> None:
    if job.status in JOB_FINISHED:
        return
    if job.status == JobStatus.queued:
        mark_running(session, job)
    job.progress = progress
    job.step = step
    history = {key: list(values) for key, values in (job.metrics or {}).items()}
    for key, value in metrics.items():
        history.setdefault(key, []).append(value)
    job.metrics = history
    add_event(session, job, metrics)


def finish(session: Session, job: Job, *, status: JobStatus, error: str | None = None) -> bool:
    """End a job; False if it had already ended (the first ending wins)."""
    if job.status in JOB_FINISHED:
        return False
    job.status = status
    job.error = error
    job.finished_at = utcnow()
    if status == JobStatus.succeeded:
        job.progress = 1.0
    job.step = str(status)
    add_event(session, job)
    return True


def request_cancel(session: Session, *, job_id: int) -> Job:
    """Flag a job for cancelling; a queued job is cancelled at once. 409 if it has finished."""
    job = get_job(session, job_id=job_id)
    if job.status in JOB_FINISHED:
        raise JobFinished(job)
    job.cancel_requested = True
    if job.status == JobStatus.queued:
        finish(session, job, status=JobStatus.cancelled, error="cancelled before it started")
    session.flush()
    return job


def interrupted_jobs(session: Session) -> Sequence[Job]:
    return session.scalars(select(Job).where(Job.status == JobStatus.running).order_by(Job.id)).all()


def queued_jobs(session: Session) -> Sequence[Job]:
    return session.scalars(select(Job).where(Job.status == JobStatus.queued).order_by(Job.id)).all()


def requeue(session: Session, job: Job, *, why: str = "resubmitted after restart") -> None:
    """A job cut off by a restart (whose params allow it) or by a dying worker goes back to the queue."""
    job.status = JobStatus.queued
    job.finished_at = None
    job.error = None
    job.step = f"{why} (attempt {job.attempts + 1})"
    add_event(session, job)
