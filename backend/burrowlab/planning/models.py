from __future__ import annotations

import enum
from datetime import datetime

from sqlalchemy import JSON, Enum, ForeignKey, func
from sqlalchemy.orm import Mapped, mapped_column

from burrowlab.db import Base


class PlanStatus(enum.StrEnum):
    planning = "planning"
    ready = "ready"
    failed = "failed"
    cancelled = "cancelled"


class PlanRecord(Base):
    """A motor sequence planned to reach a target height, and what the model predicted for it."""

    __tablename__ = "plans"

    id: Mapped[int] = mapped_column(primary_key=True)
    job_id: Mapped[int] = mapped_column(ForeignKey("jobs.id"), index=True)
    model_id: Mapped[int | None] = mapped_column(ForeignKey("models.id", ondelete="SET NULL"), index=True)
    status: Mapped[PlanStatus] = mapped_column(
        Enum(PlanStatus, native_enum=False, length=16, validate_strings=True), default=PlanStatus.planning
    )
    method: Mapped[str] = mapped_column()
    target_height_cm: Mapped[float] = mapped_column()
    steps: Mapped[int] = mapped_column()
    perturb_scale: Mapped[float] = mapped_column()
    seed: Mapped[int] = mapped_column()
    rate_hz: Mapped[float] = mapped_column()
    positions_deg: Mapped[list[list[float]] | None] = mapped_column(JSON)
    predicted_height_cm: Mapped[list[float] | None] = mapped_column(JSON)
    start_objective_mean: Mapped[float | None] = mapped_column()
    final_objective_mean: Mapped[float | None] = mapped_column()
    seconds: Mapped[float | None] = mapped_column()
    created_at: Mapped[datetime] = mapped_column(server_default=func.current_timestamp())
    finished_at: Mapped[datetime | None] = mapped_column()
