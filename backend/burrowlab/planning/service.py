"""Plans: requests become jobs; a worker plans; results, executions and their errors are kept here."""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from burrowlab.errors import Conflict, Invalid, NotFound
from burrowlab.jobs import service as jobs
from burrowlab.jobs.kinds import JobKind
from burrowlab.jobs.models import Job, JobStatus
from burrowlab.learning import service as models
from burrowlab.learning.models import HeightModelRecord, ModelStatus
from burrowlab.planning.models import PlanRecord, PlanStatus
from burrowlab.planning.schemas import Execution, PlanCreate
from burrowlab.planning.spec import PlanRequest
from burrowlab.planning.tasks import PlanPayload, plan_task
from burrowlab.robot.gaits import PlanParams
from burrowlab.robot.safety import SERVO_SPEED_DEG_S, UnsafeSequence, check_sequence
from burrowlab.timeutil import utcnow
from burrowlab.trials import service as trials
from burrowlab.trials.models import Batch, Sample, Trial

PLAN_KIND = "plan"
DEFAULT_ALIAS = "champion"


class PlanNotFound(NotFound):
    def __init__(self, plan_id: int) -> None:
        super().__init__(f"plan {plan_id} not found")


def model_for(session: Session, model_id: int | None, loc: tuple) -> HeightModelRecord:
    try:
        record = (
            models.resolve_alias(session, alias=DEFAULT_ALIAS)
            if model_id is None
            else models.get_model(session, model_id=model_id)
        )
    except NotFound as missing:
        raise Invalid(f"{missing.detail}: train a model (POST /api/models) or name one", loc=loc) from None
    if record.status != ModelStatus.ready:
        raise Invalid(f"model {record.id} is not trained (it is {record.status})", loc=loc)
    return record


def create_plans(
    session: Session, *, requests: Sequence[PlanCreate], loc_prefix: tuple = ("body",)
) -> list[PlanRecord]:
    """One job for all the requests (they are planned together); each request is a plan row."""
    if len({r.steps for r in requests}) > 1:
        raise Invalid("plans requested together must have the same number of steps", loc=(*loc_prefix, "steps"))
    chosen = []
    for i, request in enumerate(requests):
        loc = (*loc_prefix, "model_id") if len(requests) == 1 else (*loc_prefix, i, "model_id")
        chosen.append(model_for(session, request.model_id, loc))
    if len({m.id for m in chosen}) > 1:
        raise Invalid("plans requested together must use the same model", loc=(*loc_prefix, "model_id"))
    job = jobs.create_job(session, kind=PLAN_KIND, params={"requests": [r.model_dump() for r in requests]})
    records = [
        PlanRecord(
            job_id=job.id,
            model_id=model.id,
            status=PlanStatus.planning,
            method=request.method,
            target_height_cm=request.target_height_cm,
            steps=request.steps,
            perturb_scale=request.perturb_scale,
            seed=request.seed,
            rate_hz=request.rate_hz,
        )
        for request, model in zip(requests, chosen, strict=True)
    ]
    session.add_all(records)
    session.flush()
    job.params = {**job.params, "plan_ids": [r.id for r in records]}
    session.flush()
    return records


def get_plan(session: Session, *, plan_id: int) -> PlanRecord:
    record = session.get(PlanRecord, plan_id)
    if record is None:
        raise PlanNotFound(plan_id)
    return record


def list_plans(session: Session, *, limit: int = 100, offset: int = 0) -> Sequence[PlanRecord]:
    return session.scalars(select(PlanRecord).order_by(PlanRecord.id.desc()).limit(limit).offset(offset)).all()


def execute(session: Session, *, plan_id: int, count: int, seed: int) -> Batch:
    record = get_plan(session, plan_id=plan_id)
    if record.status != PlanStatus.ready or record.positions_deg is None:
        raise Conflict(f"plan {plan_id} is {record.status}; only a ready plan can be executed")
    try:
        check_sequence(np.asarray(record.positions_deg), record.rate_hz)
    except UnsafeSequence as unsafe:
        raise Invalid(f"plan {plan_id} cannot be executed safely: {unsafe}", loc=("path", "plan_id")) from None
    params = PlanParams(plan_id=record.id, positions_deg=record.positions_deg)
    return trials.create_playback_batch(session, params=params, count=count, seed=seed, rate_hz=record.rate_hz)


def executions(session: Session, *, plan: PlanRecord) -> list[Execution]:
    """Each trial that played this plan, with its measured middle height against the prediction."""
    linked = session.scalars(select(Trial).where(Trial.plan_id == plan.id).order_by(Trial.id)).all()
    predicted = np.asarray(plan.predicted_height_cm or [], dtype=float)
    curves: dict[int, list[float]] = {t.id: [] for t in linked}
    for trial_id, height in session.execute(  # one query for every execution's samples
        select(Sample.trial_id, Sample.height_mid_cm)
        .where(Sample.trial_id.in_(curves))
        .order_by(Sample.trial_id, Sample.seq)
    ):
        curves[trial_id].append(height)
    result = []
    for trial in linked:
        measured = np.asarray(curves[trial.id], dtype=float)
        n = min(len(measured), len(predicted))
        final_measured = float(measured[n - 1]) if n else None
        final_predicted = float(predicted[n - 1]) if n else None
        result.append(
            Execution(
                trial_id=trial.id,
                status=str(trial.status),
                measured_height_cm=measured.tolist(),
                final_measured_cm=final_measured,
                final_predicted_cm=final_predicted,
                final_error_cm=None if not n else final_measured - final_predicted,  # type: ignore[operator]
                rmse_cm=float(np.sqrt(np.mean((measured[:n] - predicted[:n]) ** 2))) if n else None,
            )
        )
    return result


def make_plan_kind(*, torch_threads: int) -> JobKind:
    def plans_of(session: Session, job: Job) -> list[PlanRecord]:
        return [get_plan(session, plan_id=i) for i in job.params["plan_ids"]]

    def prepare(session: Session, job: Job) -> PlanPayload:
        records = plans_of(session, job)
        model = models.get_model(session, model_id=records[0].model_id or 0)
        if not model.weights_path:
            raise RuntimeError(f"model {model.id} has no weights")
        weights = Path(model.weights_path).read_bytes()
        if hashlib.sha256(weights).hexdigest() != model.weights_sha256:
            raise RuntimeError(f"the weights file of model {model.id} does not match its checksum")
        requests = [
            PlanRequest(
                r.target_height_cm,
                r.steps,
                r.perturb_scale,
                r.seed,
                asked["max_evaluations_per_step"],
                max_step_deg=SERVO_SPEED_DEG_S / r.rate_hz,  # every step one the servos can make in time
            )
            for r, asked in zip(records, job.params["requests"], strict=True)
        ]
        return PlanPayload(weights=weights, requests=requests, torch_threads=torch_threads)

    def on_success(session: Session, job: Job, result: list[dict]) -> None:
        for record, planned in zip(plans_of(session, job), result, strict=True):
            record.positions_deg = planned["positions_deg"]
            record.predicted_height_cm = planned["predicted_height_cm"]
            record.start_objective_mean = planned["start_objective_mean"]
            record.final_objective_mean = planned["final_objective_mean"]
            record.seconds = planned["seconds"]
            record.status = PlanStatus.ready
            record.finished_at = utcnow()
        session.flush()

    def on_failure(session: Session, job: Job, status: JobStatus) -> None:
        for plan_id in job.params.get("plan_ids", []):
            record = session.get(PlanRecord, plan_id)
            if record is None:
                continue
            if job.status == JobStatus.queued:
                record.status = PlanStatus.planning
                continue
            record.status = PlanStatus.cancelled if status == JobStatus.cancelled else PlanStatus.failed
            record.finished_at = utcnow()
        session.flush()

    # A plan is a pure computation of seconds: if its worker dies, running it again is safe and cheap.
    return JobKind(
        name=PLAN_KIND,
        task=plan_task,
        prepare=prepare,
        on_success=on_success,
        on_failure=on_failure,
        retry_on_worker_loss=True,
    )
