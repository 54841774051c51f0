from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict

from burrowlab.jobs.models import JobStatus
from burrowlab.timeutil import UtcDateTime


class JobRead(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    kind: str
    params: dict[str, Any]
    status: JobStatus
    progress: float
    step: str | None
    metrics: dict[str, Any]
    error: str | None
    attempts: int
    cancel_requested: bool
    engine_key: str | None
    created_at: UtcDateTime
    started_at: UtcDateTime | None
    finished_at: UtcDateTime | None


class JobEventRead(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    job_id: int
    seq: int
    status: str
    progress: float
    step: str | None
    metrics: dict[str, Any]
