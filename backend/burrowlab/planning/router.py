from __future__ import annotations

import csv
import io

from fastapi import APIRouter, BackgroundTasks
from fastapi.responses import Response

from burrowlab.api_types import IdPath, Limit, Offset
from burrowlab.auth.deps import OPERATE, READ
from burrowlab.deps import EngineDep, LoopDriverDep, RunnerDep, SessionDep
from burrowlab.errors import API_RESPONSES, documented
from burrowlab.planning import loops
from burrowlab.planning import service as plans
from burrowlab.planning.schemas import (
    ExecuteAccepted,
    ExecuteRequest,
    LoopCreate,
    LoopRead,
    PlanAccepted,
    PlanBurstAccepted,
    PlanBurstCreate,
    PlanCreate,
    PlanDetail,
    PlanRead,
)
from burrowlab.robot.body import MOTOR_NAMES
from burrowlab.trials import service as trials

router = APIRouter(prefix="/api/plans", tags=["plans"], dependencies=[READ], responses=API_RESPONSES)
loops_router = APIRouter(prefix="/api/loops", tags=["loops"], dependencies=[READ], responses=API_RESPONSES)


@router.post("", status_code=202, response_model=PlanAccepted, dependencies=[OPERATE])
def create_plan(
    request: PlanCreate, session: SessionDep, engine: EngineDep, background: BackgroundTasks
) -> PlanAccepted:
    """Plan a motor sequence to a target height with the paper's TNC method, as a job."""
    (record,) = plans.create_plans(session, requests=[request])
    background.add_task(engine.submit, record.job_id)
    return PlanAccepted(plan_id=record.id, job_id=record.job_id)


@router.post("/burst", status_code=202, response_model=PlanBurstAccepted, dependencies=[OPERATE])
def create_plan_burst(
    request: PlanBurstCreate, session: SessionDep, engine: EngineDep, background: BackgroundTasks
) -> PlanBurstAccepted:
    """Several plans in one job, optimised together in one vectorised pass (same steps, same model)."""
    records = plans.create_plans(session, requests=request.requests, loc_prefix=("body", "requests"))
    background.add_task(engine.submit, records[0].job_id)
    return PlanBurstAccepted(plan_ids=[r.id for r in records], job_id=records[0].job_id)


@router.get("", response_model=list[PlanRead])
def list_plans(session: SessionDep, limit: Limit = 100, offset: Offset = 0) -> list[PlanRead]:
    return [PlanRead.model_validate(p) for p in plans.list_plans(session, limit=limit, offset=offset)]


@router.get("/{plan_id}.csv", response_class=Response, responses=documented(404))
def plan_csv(plan_id: IdPath, session: SessionDep) -> Response:
    """One row per step: the ten joint angles (degrees) and the predicted middle height."""
    record = plans.get_plan(session, plan_id=plan_id)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["step", *MOTOR_NAMES, "predicted_height_mid_cm"])
    for step, (row, height) in enumerate(
        zip(record.positions_deg or [], record.predicted_height_cm or [], strict=True)
    ):
        writer.writerow([step, *row, height])
    headers = {"Content-Disposition": f'attachment; filename="plan-{plan_id}.csv"'}
    return Response(out.getvalue(), media_type="text/csv", headers=headers)


@router.get("/{plan_id}", response_model=PlanDetail, responses=documented(404))
def get_plan(plan_id: IdPath, session: SessionDep) -> PlanDetail:
    """The plan, and for each execution its measured middle height against the prediction."""
    record = plans.get_plan(session, plan_id=plan_id)
    detail = PlanDetail.model_validate(record)
    detail.executions = plans.executions(session, plan=record)
    return detail


@router.post(
    "/{plan_id}/execute",
    status_code=201,
    response_model=ExecuteAccepted,
    dependencies=[OPERATE],
    responses=documented(404, 409),
)
def execute_plan(
    plan_id: IdPath,
    session: SessionDep,
    runner: RunnerDep,
    background: BackgroundTasks,
    request: ExecuteRequest | None = None,
) -> ExecuteAccepted:
    """Queue trials (strategy "plan") that play the positions at the plan's rate; 409 unless the plan is ready."""
    request = request or ExecuteRequest()
    batch = plans.execute(session, plan_id=plan_id, count=request.count, seed=request.seed)
    background.add_task(runner.notify)
    return ExecuteAccepted(
        plan_id=plan_id, batch_id=batch.id, trial_ids=trials.trial_ids_of(session, batch_id=batch.id)
    )


@loops_router.post("", status_code=201, response_model=LoopRead, dependencies=[OPERATE])
def start_loop(
    request: LoopCreate, session: SessionDep, driver: LoopDriverDep, background: BackgroundTasks
) -> LoopRead:
    """Plan → execute → retrain on all data → plan again, for a number of rounds; each round is jobs and trials."""
    loop = loops.start_loop(session, **request.model_dump())
    background.add_task(driver.notify)
    return LoopRead.model_validate(loop)


@loops_router.get("", response_model=list[LoopRead])
def list_loops(session: SessionDep) -> list[LoopRead]:
    return [LoopRead.model_validate(loop) for loop in loops.list_loops(session)]


@loops_router.get("/{loop_id}", response_model=LoopRead, responses=documented(404))
def get_loop(loop_id: IdPath, session: SessionDep) -> LoopRead:
    return LoopRead.model_validate(loops.get_loop(session, loop_id=loop_id))


@loops_router.post("/{loop_id}/cancel", response_model=LoopRead, dependencies=[OPERATE], responses=documented(404, 409))
def cancel_loop(loop_id: IdPath, session: SessionDep) -> LoopRead:
    """Stop advancing the loop; 409 if it has ended."""
    return LoopRead.model_validate(loops.cancel_loop(session, loop_id=loop_id))
