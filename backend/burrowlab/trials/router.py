from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, BackgroundTasks, Body, Query, Request
from fastapi.responses import Response, StreamingResponse

from burrowlab.api_types import MAX_DB_INT, IdPath, IdQuery, Limit, Offset
from burrowlab.auth.deps import OPERATE, READ
from burrowlab.deps import RunnerDep, SessionDep
from burrowlab.errors import API_RESPONSES, Invalid, documented
from burrowlab.robot.gaits import PARAMS_MODELS, TrialStrategy
from burrowlab.trials import export, results
from burrowlab.trials import service as trials
from burrowlab.trials.columns import SAMPLE_VALUE_COLUMNS
from burrowlab.trials.models import Batch, TrialStatus
from burrowlab.trials.schemas import (
    AbortResult,
    BatchCancelled,
    BatchCreate,
    BatchCreated,
    BatchRead,
    QueueRead,
    SamplesRead,
    StrategyInfo,
    TrialPage,
    TrialRead,
)

router = APIRouter(prefix="/api", dependencies=[READ], responses=API_RESPONSES)

MAX_IDS_IN_FILTER = 10_000


def _batch_read(session: SessionDep, batch: Batch, model: type[BatchRead] = BatchRead, **extra) -> BatchRead:
    counts = trials.status_counts(session, batch_ids=[batch.id])[batch.id]
    return model.model_validate({**_batch_fields(batch), "status_counts": counts, **extra})


def _batch_fields(batch: Batch) -> dict:
    return {name: getattr(batch, name) for name in BatchRead.model_fields if name != "status_counts"}


@router.get("/strategies", response_model=list[StrategyInfo], tags=["batches"])
def list_strategies() -> list[StrategyInfo]:
    """The gait strategies with their parameter schemas and defaults (the front end builds its forms from these)."""
    return [
        StrategyInfo(
            name=name,
            description=(model.__doc__ or "").strip(),
            params_schema=model.model_json_schema(),
            defaults=model().model_dump(),
        )
        for name, model in PARAMS_MODELS.items()
    ]


@router.post("/batches", status_code=201, response_model=BatchCreated, tags=["batches"], dependencies=[OPERATE])
def create_batch(
    request: Annotated[BatchCreate, Body()], session: SessionDep, runner: RunnerDep, background: BackgroundTasks
) -> BatchCreated:
    """Queue a batch of trials; ``{"preset": "paper"}`` queues the paper's 270-trial campaign."""
    batch = trials.create_batch(session, request=request)
    background.add_task(runner.notify)
    return _batch_read(session, batch, BatchCreated, trial_ids=trials.trial_ids_of(session, batch_id=batch.id))


@router.get("/batches", response_model=list[BatchRead], tags=["batches"])
def list_batches(session: SessionDep, limit: Limit = 100, offset: Offset = 0) -> list[BatchRead]:
    batches = trials.list_batches(session, limit=limit, offset=offset)
    counts = trials.status_counts(session, batch_ids=[b.id for b in batches])
    return [BatchRead.model_validate({**_batch_fields(b), "status_counts": counts[b.id]}) for b in batches]


@router.get("/batches.csv", tags=["batches"], response_class=Response)
def batches_csv(session: SessionDep) -> Response:
    """Every batch with its name and notes, newest first; text that a spreadsheet would run as a formula is
    prefixed with ' (the API's JSON keeps the text as written)."""
    batches = trials.list_batches(session, limit=None)
    headers = {"Content-Disposition": 'attachment; filename="batches.csv"'}
    return Response(export.batches_csv(batches), media_type="text/csv", headers=headers)


@router.get("/batches/{batch_id}", response_model=BatchRead, tags=["batches"], responses=documented(404))
def get_batch(batch_id: IdPath, session: SessionDep) -> BatchRead:
    return _batch_read(session, trials.get_batch(session, batch_id=batch_id))


@router.post(
    "/batches/{batch_id}/cancel",
    response_model=BatchCancelled,
    tags=["batches"],
    dependencies=[OPERATE],
    responses=documented(404),
)
def cancel_batch(batch_id: IdPath, session: SessionDep) -> BatchCancelled:
    """Drop the batch's queued trials (they are kept, marked aborted); a running trial is left to finish."""
    dropped = trials.cancel_batch(session, batch_id=batch_id)
    batch = trials.get_batch(session, batch_id=batch_id)
    return _batch_read(session, batch, BatchCancelled, dropped_trial_ids=dropped)


@router.get("/trials", response_model=TrialPage, tags=["trials"])
def list_trials(
    session: SessionDep,
    batch_id: IdQuery = None,
    strategy: TrialStrategy | None = None,
    status: TrialStatus | None = None,
    limit: Limit = 100,
    offset: Offset = 0,
) -> TrialPage:
    items, total = trials.list_trials(
        session, batch_id=batch_id, strategy=strategy, status=status, limit=limit, offset=offset
    )
    return TrialPage(items=[TrialRead.model_validate(t) for t in items], total=total, limit=limit, offset=offset)


@router.get("/trials/{trial_id}", response_model=TrialRead, tags=["trials"], responses=documented(404))
def get_trial(trial_id: IdPath, session: SessionDep) -> TrialRead:
    return TrialRead.model_validate(trials.get_trial(session, trial_id=trial_id))


@router.get("/trials/{trial_id}/samples", response_model=SamplesRead, tags=["trials"], responses=documented(404))
def get_samples(
    trial_id: IdPath,
    session: SessionDep,
    offset: Offset = 0,
    limit: Annotated[int | None, Query(ge=1, le=MAX_DB_INT)] = None,
) -> SamplesRead:
    rows = trials.trial_samples(session, trial_id=trial_id, offset=offset, limit=limit)
    return SamplesRead(
        trial_id=trial_id,
        columns=list(SAMPLE_VALUE_COLUMNS),
        samples=[{name: getattr(row, name) for name in SAMPLE_VALUE_COLUMNS} for row in rows],
    )


def _csv_response(request: Request, query, filename: str) -> StreamingResponse:
    return StreamingResponse(
        export.iter_trials_csv(request.app.state.sessions, query, request.app.state.csv_cache),
        media_type="text/csv",
        headers={"Content-Disposition": f'attachment; filename="{filename}"'},
    )


@router.get(
    "/trials/{trial_id}/samples.csv", tags=["trials"], response_class=StreamingResponse, responses=documented(404)
)
def trial_csv(trial_id: IdPath, session: SessionDep, request: Request) -> StreamingResponse:
    trials.get_trial(session, trial_id=trial_id)
    return _csv_response(request, export.matching_trials(trial_ids=[trial_id]), f"trial-{trial_id}.csv")


def _parse_ids(values: list[str] | None) -> list[int] | None:
    if not values:
        return None
    ids: list[int] = []
    for value in values:
        for part in value.split(","):
            part = part.strip()
            if not part:
                continue
            if not part.isdigit() or not 1 <= int(part) <= MAX_DB_INT:
                raise Invalid(f"trial_ids: {part!r} is not a trial id", loc=("query", "trial_ids"))
            ids.append(int(part))
    if len(ids) > MAX_IDS_IN_FILTER:
        raise Invalid(f"trial_ids: at most {MAX_IDS_IN_FILTER} ids", loc=("query", "trial_ids"))
    return ids


@router.get("/datasets/samples.csv", tags=["datasets"], response_class=StreamingResponse, responses=documented(404))
def dataset_csv(
    request: Request,
    session: SessionDep,
    batch_id: IdQuery = None,
    strategy: TrialStrategy | None = None,
    trial_ids: Annotated[list[str] | None, Query(description="ids, repeated or comma-separated")] = None,
) -> StreamingResponse:
    """Every sample of the trials that match all the filters given (all trials when none is)."""
    ids = _parse_ids(trial_ids)
    if batch_id is not None:
        trials.get_batch(session, batch_id=batch_id)
    query = export.matching_trials(trial_ids=ids, batch_id=batch_id, strategy=strategy)
    return _csv_response(request, query, "samples.csv")


@router.get("/results", tags=["results"])
def results_bands(session: SessionDep) -> dict:
    """The paper's figure as data: per strategy, middle height against motor actions, mean and sd over the
    strategy's succeeded trials."""
    return {
        "bands": [
            {
                "strategy": band.strategy,
                "n_trials": band.n_trials,
                "actions": band.actions.tolist(),
                "mean_cm": band.mean_cm.tolist(),
                "sd_cm": band.sd_cm.tolist(),
            }
            for band in results.bands(results.stored_curves(session))
        ]
    }


@router.get("/queue", response_model=QueueRead, tags=["queue"])
def get_queue(session: SessionDep, runner: RunnerDep) -> QueueRead:
    state, current = runner.state()
    return QueueRead(
        state=state,
        current_trial_id=current,
        queued=trials.queued_count(session),
        robot=runner.robot.kind,
        estop=runner.estopped,
        pause_reason=runner.pause_reason,
        blocked_reason=runner.blocked_reason,
    )


@router.post("/queue/pause", response_model=QueueRead, tags=["queue"], dependencies=[OPERATE])
def pause_queue(session: SessionDep, runner: RunnerDep) -> QueueRead:
    """Stop taking new trials once the current one has finished."""
    runner.pause()
    return get_queue(session, runner)


@router.post(
    "/queue/resume", response_model=QueueRead, tags=["queue"], dependencies=[OPERATE], responses=documented(409)
)
def resume_queue(session: SessionDep, runner: RunnerDep) -> QueueRead:
    runner.resume()
    return get_queue(session, runner)


@router.post(
    "/queue/abort", response_model=AbortResult, tags=["queue"], dependencies=[OPERATE], responses=documented(409)
)
def abort_trial(runner: RunnerDep) -> AbortResult:
    """End the running trial now (its samples are kept, status aborted); 409 when none is running."""
    return AbortResult(aborted_trial_id=runner.abort())
