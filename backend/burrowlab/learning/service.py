"""The model registry and the training job's API side: choosing trials, building the payload, storing results."""

from __future__ import annotations

import hashlib
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from sqlalchemy import delete, select
from sqlalchemy.orm import Session

from burrowlab.errors import Conflict, Invalid, NotFound
from burrowlab.jobs import service as jobs
from burrowlab.jobs.kinds import JobKind
from burrowlab.jobs.models import Job, JobStatus
from burrowlab.learning.config import HeightModelConfig, dataset_digest
from burrowlab.learning.dataset import TrialData
from burrowlab.learning.models import HeightModelRecord, ModelAlias, ModelStatus
from burrowlab.learning.schemas import TrainRequest, TrialFilter
from burrowlab.learning.tasks import TrainPayload, train_task
from burrowlab.timeutil import utcnow
from burrowlab.trials.columns import CMD_COLUMNS
from burrowlab.trials.models import FINISHED, Sample, Trial

TRAIN_KIND = "train"
MIN_SAMPLES_PER_TRIAL = 2


class ModelNotFound(NotFound):
    def __init__(self, model_id: int) -> None:
        super().__init__(f"model {model_id} not found")


def matching_trials(session: Session, *, trial_filter: TrialFilter) -> Sequence[tuple[int, int]]:
    """(trial id, sample count) of every finished trial the filter admits."""
    query = select(Trial.id, Trial.n_samples).where(
        Trial.status.in_(FINISHED), Trial.n_samples >= MIN_SAMPLES_PER_TRIAL
    )
    if trial_filter.batch_ids is not None:
        query = query.where(Trial.batch_id.in_(trial_filter.batch_ids))
    if trial_filter.strategies is not None:
        query = query.where(Trial.strategy.in_(trial_filter.strategies))
    return [(row[0], row[1]) for row in session.execute(query.order_by(Trial.id))]


def start_training(session: Session, *, request: TrainRequest, code_version: str) -> HeightModelRecord:
    counts = matching_trials(session, trial_filter=request.trial_filter)
    if not counts:
        raise Invalid("no trials match: run some trials or widen the filter", loc=("body", "trial_filter"))
    if len(counts) < 2:
        raise Invalid("only one trial matches; training needs two (one held out)", loc=("body", "trial_filter"))
    job = jobs.create_job(session, kind=TRAIN_KIND, params=request.model_dump(mode="json"))
    record = HeightModelRecord(
        job_id=job.id,
        status=ModelStatus.training,
        hyperparameters=request.hyperparameters.model_dump(),
        trial_filter=request.trial_filter.model_dump(mode="json"),
        epochs=request.epochs,
        seed=request.seed,
        trial_ids=[trial_id for trial_id, _ in counts],
        n_trials=len(counts),
        n_samples=sum(n for _, n in counts),
        dataset_digest=dataset_digest(counts),
        code_version=code_version,
    )
    session.add(record)
    session.flush()
    job.params = {**job.params, "model_id": record.id}
    session.flush()
    return record


def load_trial_data(session: Session, *, trial_ids: Sequence[int]) -> TrialData:
    """Commanded angles and middle heights of the given trials, in trial then time order."""
    columns = [getattr(Sample, name) for name in CMD_COLUMNS]
    rows = session.execute(
        select(Sample.trial_id, *columns, Sample.height_mid_cm)
        .where(Sample.trial_id.in_(trial_ids))
        .order_by(Sample.trial_id, Sample.seq)
    ).all()
    strategies = dict(session.execute(select(Trial.id, Trial.strategy).where(Trial.id.in_(trial_ids))).all())
    table = np.array([tuple(r) for r in rows], dtype=float).reshape(-1, 12)
    ids = table[:, 0].astype(int)
    boundaries = np.flatnonzero(np.diff(ids)) + 1
    chunks = np.split(table, boundaries) if len(table) else []
    present = [int(chunk[0, 0]) for chunk in chunks]
    return TrialData(
        trial_ids=present,
        strategies=[strategies[i] for i in present],
        inputs=[chunk[:, 1:11] for chunk in chunks],
        heights=[chunk[:, 11] for chunk in chunks],
    )


def get_model(session: Session, *, model_id: int) -> HeightModelRecord:
    record = session.get(HeightModelRecord, model_id)
    if record is None:
        raise ModelNotFound(model_id)
    return record


def list_models(session: Session, *, limit: int = 100, offset: int = 0) -> Sequence[HeightModelRecord]:
    return session.scalars(
        select(HeightModelRecord).order_by(HeightModelRecord.id.desc()).limit(limit).offset(offset)
    ).all()


def aliases_of(session: Session, *, model_ids: Sequence[int]) -> dict[int, list[str]]:
    result: dict[int, list[str]] = {i: [] for i in model_ids}
    for alias, model_id in session.execute(
        select(ModelAlias.alias, ModelAlias.model_id)
        .where(ModelAlias.model_id.in_(model_ids))
        .order_by(ModelAlias.alias)
    ):
        result[model_id].append(alias)
    return result


def resolve_alias(session: Session, *, alias: str) -> HeightModelRecord:
    row = session.get(ModelAlias, alias)
    if row is None:
        raise NotFound(f"no model has the alias {alias!r}")
    return get_model(session, model_id=row.model_id)


def set_alias(session: Session, *, model_id: int, alias: str) -> HeightModelRecord:
    record = get_model(session, model_id=model_id)
    if record.status != ModelStatus.ready:
        raise Conflict(f"model {model_id} is {record.status}; only a ready model can carry an alias")
    row = session.get(ModelAlias, alias)
    if row is None:
        session.add(ModelAlias(alias=alias, model_id=model_id, updated_at=utcnow()))
    else:
        row.model_id, row.updated_at = model_id, utcnow()
    session.flush()
    return record


def delete_model(session: Session, *, model_id: int) -> None:
    record = get_model(session, model_id=model_id)
    if record.status == ModelStatus.training:
        raise Conflict(f"model {model_id} is still training; cancel job {record.job_id} first")
    path = record.weights_path
    session.execute(delete(ModelAlias).where(ModelAlias.model_id == model_id))
    session.delete(record)
    session.flush()
    if path:
        Path(path).unlink(missing_ok=True)


def _write_atomically(path: Path, blob: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(".partial")
    with partial.open("wb") as handle:
        handle.write(blob)
        handle.flush()
        os.fsync(handle.fileno())
    partial.replace(path)


def make_train_kind(*, models_dir: Path, torch_threads: int) -> JobKind:
    """The "train" job kind, bound to where weights are kept and how many threads torch may use."""

    def record_of(session: Session, job: Job) -> HeightModelRecord:
        return get_model(session, model_id=int(job.params["model_id"]))

    def prepare(session: Session, job: Job) -> TrainPayload:
        record = record_of(session, job)
        return TrainPayload(
            data=load_trial_data(session, trial_ids=record.trial_ids),
            config=HeightModelConfig(**record.hyperparameters),
            epochs=record.epochs,
            seed=record.seed,
            torch_threads=torch_threads,
        )

    def on_success(session: Session, job: Job, result) -> None:  # type: ignore[no-untyped-def]
        record = record_of(session, job)
        path = models_dir / f"model-{record.id}.pt"
        _write_atomically(path, result.weights)
        record.weights_path = str(path)
        record.weights_sha256 = hashlib.sha256(result.weights).hexdigest()
        record.validation_rmse_cm = result.validation_rmse_cm
        record.height_sd_cm = result.height_sd_cm
        record.per_strategy_rmse_cm = result.per_strategy_rmse_cm
        record.training_curve = result.curve
        record.epochs_run = result.epochs_run
        record.best_epoch = result.best_epoch
        record.validation_trial_ids = result.validation_trial_ids
        record.status = ModelStatus.ready
        record.finished_at = utcnow()
        session.flush()

    def on_failure(session: Session, job: Job, status: JobStatus) -> None:
        record = session.get(HeightModelRecord, int(job.params.get("model_id", 0)))
        if record is None:
            return
        if job.status == JobStatus.queued:  # resubmitted after a restart: training again
            record.status = ModelStatus.training
            return
        record.status = ModelStatus.cancelled if status == JobStatus.cancelled else ModelStatus.failed
        record.finished_at = utcnow()
        session.flush()

    return JobKind(name=TRAIN_KIND, task=train_task, prepare=prepare, on_success=on_success, on_failure=on_failure)
