from __future__ import annotations

import enum
from datetime import datetime

from sqlalchemy import JSON, ForeignKey, func
from sqlalchemy.orm import Mapped, mapped_column

from burrowlab.db import Base, status_column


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
    status: Mapped[PlanStatus] = status_column(PlanStatus, PlanStatus.planning)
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


class LoopStatus(enum.StrEnum):
    running = "running"
    succeeded = "succeeded"
    failed = "failed"
    cancelled = "cancelled"


class LoopPhase(enum.StrEnum):
    plan = "plan"  # next: request a plan with the current model
    planning = "planning"
    executing = "executing"
    training = "training"
    done = "done"


class LearningLoop(Base):
    """The paper's "updated in a reinforcement learning style": plan → execute → retrain on everything → again."""

    __tablename__ = "loops"

    id: Mapped[int] = mapped_column(primary_key=True)
    target_height_cm: Mapped[float] = mapped_column()
    rounds: Mapped[int] = mapped_column()
    executions_per_round: Mapped[int] = mapped_column()
    steps: Mapped[int] = mapped_column()
    seed: Mapped[int] = mapped_column()
    epochs: Mapped[int] = mapped_column()
    status: Mapped[LoopStatus] = status_column(LoopStatus, LoopStatus.running)
    phase: Mapped[LoopPhase] = status_column(LoopPhase, LoopPhase.plan)
    current_round: Mapped[int] = mapped_column(default=1)
    model_id: Mapped[int | None] = mapped_column(ForeignKey("models.id", ondelete="SET NULL"))
    # One entry per round: model, plan, trials, hit rate, the model's error on them, the retrained model.
    history: Mapped[list[dict]] = mapped_column(JSON, default=list)
    error: Mapped[str | None] = mapped_column()
    created_at: Mapped[datetime] = mapped_column(server_default=func.current_timestamp())
    finished_at: Mapped[datetime | None] = mapped_column()
