from __future__ import annotations

import enum
from datetime import datetime
from typing import Any

from sqlalchemy import JSON, ForeignKey, func
from sqlalchemy.orm import Mapped, mapped_column

from burrowlab.db import Base, status_column


class ModelStatus(enum.StrEnum):
    training = "training"
    ready = "ready"
    failed = "failed"
    cancelled = "cancelled"


class HeightModelRecord(Base):
    """A trained (or training) height model: what it learnt from, how well, and where its weights are."""

    __tablename__ = "models"

    id: Mapped[int] = mapped_column(primary_key=True)
    job_id: Mapped[int] = mapped_column(ForeignKey("jobs.id"), index=True)
    status: Mapped[ModelStatus] = status_column(ModelStatus, ModelStatus.training)
    hyperparameters: Mapped[dict[str, Any]] = mapped_column(JSON)
    trial_filter: Mapped[dict[str, Any]] = mapped_column(JSON)
    epochs: Mapped[int] = mapped_column()
    seed: Mapped[int] = mapped_column()
    trial_ids: Mapped[list[int]] = mapped_column(JSON)
    validation_trial_ids: Mapped[list[int] | None] = mapped_column(JSON)
    n_trials: Mapped[int] = mapped_column()
    n_samples: Mapped[int] = mapped_column()
    dataset_digest: Mapped[str] = mapped_column()
    validation_rmse_cm: Mapped[float | None] = mapped_column()
    height_sd_cm: Mapped[float | None] = mapped_column()
    per_strategy_rmse_cm: Mapped[dict[str, float] | None] = mapped_column(JSON)
    training_curve: Mapped[dict[str, list[float]] | None] = mapped_column(JSON)
    epochs_run: Mapped[int | None] = mapped_column()
    best_epoch: Mapped[int | None] = mapped_column()
    weights_path: Mapped[str | None] = mapped_column()
    weights_sha256: Mapped[str | None] = mapped_column()
    code_version: Mapped[str] = mapped_column()
    created_at: Mapped[datetime] = mapped_column(server_default=func.current_timestamp())
    finished_at: Mapped[datetime | None] = mapped_column()


class ModelAlias(Base):
    """A name such as "champion" pointing at one model (aliases, not stages, as MLflow learnt)."""

    __tablename__ = "model_aliases"

    alias: Mapped[str] = mapped_column(primary_key=True)
    model_id: Mapped[int] = mapped_column(ForeignKey("models.id", ondelete="CASCADE"), index=True)
    updated_at: Mapped[datetime] = mapped_column(server_default=func.current_timestamp())
