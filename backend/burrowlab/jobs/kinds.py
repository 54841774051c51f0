"""What a kind of job is: the task a worker runs, and what the API process does before and after."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from sqlalchemy.orm import Session

from burrowlab.jobs.context import JobContext
from burrowlab.jobs.models import Job, JobStatus


@dataclass(frozen=True)
class JobKind:
    name: str
    # Runs in a Dask worker: a module-level function, so workers import it rather than unpickle code.
    task: Callable[[JobContext, Any], Any]
    # API side, before submitting: builds the task's payload from the database (workers have no credentials).
    prepare: Callable[[Session, Job], Any]
    # API side, after the task returned: stores its result.
    on_success: Callable[[Session, Job, Any], None]
    # API side, when the job ended any other way (failed, cancelled, interrupted).
    on_failure: Callable[[Session, Job, JobStatus], None] = lambda _session, _job, _status: None
    # Transient: when the worker running it dies, run it once more (a pure, short computation, e.g. a plan).
    # Otherwise the job fails, saying so: a worker that died once (out of memory, say) would likely die again.
    retry_on_worker_loss: bool = False
