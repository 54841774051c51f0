from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator
from typing import Annotated

from fastapi import APIRouter, Header, Query, Request
from fastapi.responses import StreamingResponse
from starlette.concurrency import run_in_threadpool

from burrowlab.api_types import IdPath, Limit, Offset
from burrowlab.auth.deps import OPERATE, READ
from burrowlab.deps import EngineDep, SessionDep
from burrowlab.errors import API_RESPONSES, documented
from burrowlab.jobs import service as jobs
from burrowlab.jobs.models import JOB_FINISHED, JobStatus
from burrowlab.jobs.schemas import JobEventRead, JobRead

router = APIRouter(prefix="/api/jobs", tags=["jobs"], dependencies=[READ], responses=API_RESPONSES)

EVENT_POLL_S = 0.2
KEEPALIVE_S = 15.0


@router.get("", response_model=list[JobRead])
def list_jobs(
    session: SessionDep,
    kind: str | None = None,
    status: JobStatus | None = None,
    limit: Limit = 100,
    offset: Offset = 0,
) -> list[JobRead]:
    return [
        JobRead.model_validate(j) for j in jobs.list_jobs(session, kind=kind, status=status, limit=limit, offset=offset)
    ]


@router.get("/{job_id}", response_model=JobRead, responses=documented(404))
def get_job(job_id: IdPath, session: SessionDep) -> JobRead:
    return JobRead.model_validate(jobs.get_job(session, job_id=job_id))


@router.post("/{job_id}/cancel", response_model=JobRead, dependencies=[OPERATE], responses=documented(404, 409))
def cancel_job(job_id: IdPath, session: SessionDep, engine: EngineDep) -> JobRead:
    """Cancel a job: at once if it has not started; a running task stops at its next check (forced after a grace
    period). 409 if the job has already finished."""
    started = jobs.get_job(session, job_id=job_id).status == JobStatus.running
    job = jobs.request_cancel(session, job_id=job_id)
    engine.cancel(job_id, started=started)
    return JobRead.model_validate(job)


def _sse(event: str, data: dict, event_id: int | None = None) -> str:
    head = f"id: {event_id}\n" if event_id is not None else ""
    return f"{head}event: {event}\ndata: {json.dumps(data)}\n\n"


@router.get("/{job_id}/events", response_class=StreamingResponse, responses=documented(404))
async def job_events(
    job_id: IdPath,
    request: Request,
    after: Annotated[int | None, Query(ge=0, description="resume after this event id")] = None,
    last_event_id: Annotated[str | None, Header()] = None,
) -> StreamingResponse:
    """Server-Sent Events: one ``progress`` event per change of the job, then one ``final`` event with the job.

    Each event has an id; a client that reconnects with ``Last-Event-ID`` (or ``?after=``) gets what it missed.
    """
    sessions = request.app.state.sessions

    def snapshot(cursor: int) -> tuple[list[JobEventRead], JobRead]:
        with sessions() as session:
            job = jobs.get_job(session, job_id=job_id)
            events = [JobEventRead.model_validate(e) for e in jobs.events_after(session, job_id=job_id, after=cursor)]
            return events, JobRead.model_validate(job)

    start = after if after is not None else int(last_event_id) if (last_event_id or "").isdigit() else 0
    await run_in_threadpool(snapshot, start)  # 404 before the stream starts

    async def stream() -> AsyncIterator[str]:
        cursor, idle = start, 0.0
        while True:
            events, job = await run_in_threadpool(snapshot, cursor)
            for event in events:
                cursor = event.seq
                yield _sse("progress", event.model_dump(mode="json"), event.seq)
            if job.status in JOB_FINISHED and not events:
                yield _sse("final", job.model_dump(mode="json"), cursor)
                return
            if await request.is_disconnected():
                return
            idle = 0.0 if events else idle + EVENT_POLL_S
            if idle >= KEEPALIVE_S:
                idle = 0.0
                yield ": keep-alive\n\n"
            await asyncio.sleep(EVENT_POLL_S)

    return StreamingResponse(stream(), media_type="text/event-stream", headers={"Cache-Control": "no-cache"})
