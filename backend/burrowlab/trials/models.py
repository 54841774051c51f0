from __future__ import annotations

import enum
from datetime import datetime
from typing import Any

from sqlalchemy import JSON, ForeignKey, Index, func
from sqlalchemy.orm import Mapped, mapped_column, relationship

from burrowlab.db import Base, status_column


class TrialStatus(enum.StrEnum):
    queued = "queued"
    running = "running"
    succeeded = "succeeded"
    aborted = "aborted"
    failed = "failed"


FINISHED = (TrialStatus.succeeded, TrialStatus.aborted, TrialStatus.failed)


class Batch(Base):
    __tablename__ = "batches"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str | None] = mapped_column()
    notes: Mapped[str | None] = mapped_column()
    strategy: Mapped[str | None] = mapped_column()  # None for a preset that mixes strategies
    preset: Mapped[str | None] = mapped_column()
    params: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    seed: Mapped[int] = mapped_column()
    count: Mapped[int] = mapped_column()
    duration_s: Mapped[float] = mapped_column()
    rate_hz: Mapped[float] = mapped_column()
    created_at: Mapped[datetime] = mapped_column(server_default=func.current_timestamp())

    trials: Mapped[list[Trial]] = relationship(back_populates="batch", order_by="Trial.id")


class Trial(Base):
    __tablename__ = "trials"
    __table_args__ = (Index("ix_trials_status_id", "status", "id"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    batch_id: Mapped[int] = mapped_column(ForeignKey("batches.id"), index=True)
    index_in_batch: Mapped[int] = mapped_column()
    strategy: Mapped[str] = mapped_column(index=True)
    params: Mapped[dict[str, Any]] = mapped_column(JSON)
    seed: Mapped[int] = mapped_column()
    rate_hz: Mapped[float] = mapped_column()
    duration_s: Mapped[float] = mapped_column()
    status: Mapped[TrialStatus] = status_column(TrialStatus, TrialStatus.queued)
    exit_reason: Mapped[str | None] = mapped_column()
    calibration_id: Mapped[int | None] = mapped_column(ForeignKey("calibrations.id"))
    robot: Mapped[str | None] = mapped_column()
    plan_id: Mapped[int | None] = mapped_column(ForeignKey("plans.id", ondelete="SET NULL"), index=True)
    created_at: Mapped[datetime] = mapped_column(server_default=func.current_timestamp())
    started_at: Mapped[datetime | None] = mapped_column()
    finished_at: Mapped[datetime | None] = mapped_column()
    # Summaries of the middle sensor, written in the same transaction as the samples they summarise.
    n_samples: Mapped[int] = mapped_column(default=0)
    final_height_cm: Mapped[float | None] = mapped_column()
    min_height_cm: Mapped[float | None] = mapped_column()

    batch: Mapped[Batch] = relationship(back_populates="trials")


class Sample(Base):
    """One control cycle: the command computed at ``t_s`` and what the sensors read once it had acted."""

    __tablename__ = "samples"

    trial_id: Mapped[int] = mapped_column(ForeignKey("trials.id", ondelete="CASCADE"), primary_key=True)
    seq: Mapped[int] = mapped_column(primary_key=True)
    t_s: Mapped[float] = mapped_column()
    cmd_yaw_0: Mapped[float] = mapped_column()
    cmd_yaw_1: Mapped[float] = mapped_column()
    cmd_yaw_2: Mapped[float] = mapped_column()
    cmd_yaw_3: Mapped[float] = mapped_column()
    cmd_yaw_4: Mapped[float] = mapped_column()
    cmd_pitch_0: Mapped[float] = mapped_column()
    cmd_pitch_1: Mapped[float] = mapped_column()
    cmd_pitch_2: Mapped[float] = mapped_column()
    cmd_pitch_3: Mapped[float] = mapped_column()
    cmd_pitch_4: Mapped[float] = mapped_column()
    pos_yaw_0: Mapped[float] = mapped_column()
    pos_yaw_1: Mapped[float] = mapped_column()
    pos_yaw_2: Mapped[float] = mapped_column()
    pos_yaw_3: Mapped[float] = mapped_column()
    pos_yaw_4: Mapped[float] = mapped_column()
    pos_pitch_0: Mapped[float] = mapped_column()
    pos_pitch_1: Mapped[float] = mapped_column()
    pos_pitch_2: Mapped[float] = mapped_column()
    pos_pitch_3: Mapped[float] = mapped_column()
    pos_pitch_4: Mapped[float] = mapped_column()
    b_head_x: Mapped[float] = mapped_column()
    b_head_y: Mapped[float] = mapped_column()
    b_head_z: Mapped[float] = mapped_column()
    b_mid_x: Mapped[float] = mapped_column()
    b_mid_y: Mapped[float] = mapped_column()
    b_mid_z: Mapped[float] = mapped_column()
    b_tail_x: Mapped[float] = mapped_column()
    b_tail_y: Mapped[float] = mapped_column()
    b_tail_z: Mapped[float] = mapped_column()
    height_head_cm: Mapped[float] = mapped_column()
    height_mid_cm: Mapped[float] = mapped_column()
    height_tail_cm: Mapped[float] = mapped_column()
    # Servo health, where the robot reports it (blank on the simulator): the worst of the ten axes.
    max_load_pct: Mapped[float | None] = mapped_column()
    min_voltage_v: Mapped[float | None] = mapped_column()
    max_temperature_c: Mapped[float | None] = mapped_column()
