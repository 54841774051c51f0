"""Batches, trials and samples: the rules. Routers and the runner call these; they flush, never commit."""

from __future__ import annotations

from collections.abc import Sequence

from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from burrowlab.errors import NotFound
from burrowlab.robot.gaits import PlanParams, TrialStrategy
from burrowlab.timeutil import utcnow
from burrowlab.trials.models import Batch, Sample, Trial, TrialStatus
from burrowlab.trials.presets import PRESETS, PlannedTrial
from burrowlab.trials.schemas import GaitBatch, PresetBatch

INTERRUPTED_REASON = "interrupted: the server stopped while the trial was running"
CANCELLED_REASON = "cancelled before it started (batch cancelled)"


class BatchNotFound(NotFound):
    def __init__(self, batch_id: int) -> None:
        super().__init__(f"batch {batch_id} not found")


class TrialNotFound(NotFound):
    def __init__(self, trial_id: int) -> None:
        super().__init__(f"trial {trial_id} not found")


def create_batch(session: Session, *, request: GaitBatch | PresetBatch) -> Batch:
    """Queue a whole batch at once; the request has been validated in full before anything is written."""
    if isinstance(request, PresetBatch):
        planned = PRESETS[request.preset]()
        batch = Batch(strategy=None, preset=request.preset, params={}, count=len(planned))
    else:
        planned = [PlannedTrial(request.strategy, request.params)] * request.count
        batch = Batch(strategy=request.strategy, preset=None, params=request.params.model_dump(), count=request.count)
    batch.seed, batch.duration_s, batch.rate_hz = request.seed, request.duration_s, request.rate_hz
    batch.name, batch.notes = request.name, request.notes
    session.add(batch)
    session.flush()
    trials = [
        Trial(
            batch_id=batch.id,
            index_in_batch=i,
            strategy=p.strategy,
            params=p.params.model_dump(),
            seed=request.seed + i,
            rate_hz=request.rate_hz,
            duration_s=request.duration_s,
            status=TrialStatus.queued,
        )
        for i, p in enumerate(planned)
    ]
    session.add_all(trials)
    session.flush()
    return batch


def create_playback_batch(session: Session, *, params: PlanParams, count: int, seed: int, rate_hz: float) -> Batch:
    """Queue ``count`` executions of a planned sequence, one sample per planned step, in fresh beds."""
    steps = len(params.positions_deg)
    batch = Batch(
        strategy="plan",
        preset=None,
        params={"plan_id": params.plan_id},
        count=count,
        seed=seed,
        duration_s=steps / rate_hz,
        rate_hz=rate_hz,
    )
    session.add(batch)
    session.flush()
    session.add_all(
        Trial(
            batch_id=batch.id,
            index_in_batch=i,
            strategy="plan",
            params=params.model_dump(),
            seed=seed + i,
            rate_hz=rate_hz,
            duration_s=steps / rate_hz,
            status=TrialStatus.queued,
            plan_id=params.plan_id,
        )
        for i in range(count)
    )
    session.flush()
    return batch


def get_batch(session: Session, *, batch_id: int) -> Batch:
    batch = session.get(Batch, batch_id)
    if batch is None:
        raise BatchNotFound(batch_id)
    return batch


def list_batches(session: Session, *, limit: int | None = 100, offset: int = 0) -> Sequence[Batch]:
    return session.scalars(select(Batch).order_by(Batch.id.desc()).limit(limit).offset(offset)).all()


def status_counts(session: Session, *, batch_ids: Sequence[int]) -> dict[int, dict[TrialStatus, int]]:
    counts: dict[int, dict[TrialStatus, int]] = {b: dict.fromkeys(TrialStatus, 0) for b in batch_ids}
    rows = session.execute(
        select(Trial.batch_id, Trial.status, func.count())
        .where(Trial.batch_id.in_(batch_ids))
        .group_by(Trial.batch_id, Trial.status)
    )
    for batch_id, status, n in rows:
        counts[batch_id][TrialStatus(status)] = n
    return counts


def trial_ids_of(session: Session, *, batch_id: int) -> list[int]:
    return list(session.scalars(select(Trial.id).where(Trial.batch_id == batch_id).order_by(Trial.id)))


def cancel_batch(session: Session, *, batch_id: int) -> list[int]:
    """Drop the batch's queued trials (kept as aborted, so the record shows what was planned)."""
    get_batch(session, batch_id=batch_id)
    dropped = session.scalars(
        update(Trial)
        .where(Trial.batch_id == batch_id, Trial.status == TrialStatus.queued)
        .values(status=TrialStatus.aborted, exit_reason=CANCELLED_REASON, finished_at=utcnow())
        .returning(Trial.id)
    ).all()
    return sorted(dropped)


def get_trial(session: Session, *, trial_id: int) -> Trial:
    trial = session.get(Trial, trial_id)
    if trial is None:
        raise TrialNotFound(trial_id)
    return trial


def list_trials(
    session: Session,
    *,
    batch_id: int | None = None,
    strategy: TrialStrategy | None = None,
    status: TrialStatus | None = None,
    limit: int = 100,
    offset: int = 0,
) -> tuple[Sequence[Trial], int]:
    query = select(Trial)
    if batch_id is not None:
        query = query.where(Trial.batch_id == batch_id)
    if strategy is not None:
        query = query.where(Trial.strategy == strategy)
    if status is not None:
        query = query.where(Trial.status == status)
    total = session.scalar(select(func.count()).select_from(query.subquery())) or 0
    items = session.scalars(query.order_by(Trial.id).limit(limit).offset(offset)).all()
    return items, total


def trial_samples(session: Session, *, trial_id: int, offset: int = 0, limit: int | None = None) -> list[Sample]:
    get_trial(session, trial_id=trial_id)
    query = select(Sample).where(Sample.trial_id == trial_id).order_by(Sample.seq).offset(offset)
    if limit is not None:
        query = query.limit(limit)
    return list(session.scalars(query))


def queued_count(session: Session) -> int:
    return session.scalar(select(func.count()).where(Trial.status == TrialStatus.queued)) or 0


def claim_next_trial(session: Session, *, robot: str, calibration_id: int) -> Trial | None:
    """Atomically move the oldest queued trial to running (a trial is never claimed twice)."""
    next_id = select(Trial.id).where(Trial.status == TrialStatus.queued).order_by(Trial.id).limit(1)
    claimed = session.scalar(
        update(Trial)
        .where(Trial.id == next_id.scalar_subquery(), Trial.status == TrialStatus.queued)
        .values(status=TrialStatus.running, started_at=utcnow(), robot=robot, calibration_id=calibration_id)
        .returning(Trial.id)
    )
    return None if claimed is None else session.get(Trial, claimed, populate_existing=True)


def append_samples(session: Session, *, trial_id: int, rows: list[dict[str, float | int]]) -> None:
    """Insert a run of samples and bring the trial's summaries up to date in the same transaction."""
    if not rows:
        return
    session.execute(Sample.__table__.insert(), rows)
    lowest = min(row["height_mid_cm"] for row in rows)
    trial = get_trial(session, trial_id=trial_id)
    trial.n_samples += len(rows)
    trial.final_height_cm = float(rows[-1]["height_mid_cm"])
    trial.min_height_cm = lowest if trial.min_height_cm is None else min(trial.min_height_cm, lowest)
    session.flush()


def finish_trial(session: Session, *, trial_id: int, status: TrialStatus, reason: str) -> None:
    trial = get_trial(session, trial_id=trial_id)
    trial.status = status
    trial.exit_reason = reason
    trial.finished_at = utcnow()
    session.flush()


def fail_interrupted_trials(session: Session) -> list[int]:
    """At start-up: a trial still marked running was cut off by a crash or kill. Its samples stay."""
    return sorted(
        session.scalars(
            update(Trial)
            .where(Trial.status == TrialStatus.running)
            .values(status=TrialStatus.failed, exit_reason=INTERRUPTED_REASON, finished_at=utcnow())
            .returning(Trial.id)
        ).all()
    )
