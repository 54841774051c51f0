from __future__ import annotations

from fastapi import APIRouter, BackgroundTasks, Response

from burrowlab.api_types import IdPath, Limit, Offset
from burrowlab.auth.deps import ADMIN, OPERATE, READ
from burrowlab.deps import EngineDep, SessionDep, SettingsDep
from burrowlab.errors import API_RESPONSES, documented
from burrowlab.learning import service as models
from burrowlab.learning.models import HeightModelRecord
from burrowlab.learning.schemas import AliasRequest, ModelDetail, ModelRead, TrainAccepted, TrainRequest

router = APIRouter(prefix="/api/models", tags=["models"], dependencies=[READ], responses=API_RESPONSES)


def _with_aliases(read: ModelRead, aliases: list[str]) -> ModelRead:
    read.aliases = aliases
    return read


def _read(session: SessionDep, record: HeightModelRecord, model: type[ModelRead] = ModelRead) -> ModelRead:
    return _with_aliases(model.model_validate(record), models.aliases_of(session, model_ids=[record.id])[record.id])


@router.post("", status_code=202, response_model=TrainAccepted, dependencies=[OPERATE])
def train_model(
    request: TrainRequest, session: SessionDep, engine: EngineDep, settings: SettingsDep, background: BackgroundTasks
) -> TrainAccepted:
    """Train a height model on stored trials as a background job; follow it at /api/jobs/{job_id}/events."""
    record = models.start_training(session, request=request, code_version=settings.code_version)
    background.add_task(engine.submit, record.job_id)  # after the commit: the engine reads the row
    return TrainAccepted(model_id=record.id, job_id=record.job_id)


@router.get("", response_model=list[ModelRead])
def list_models(session: SessionDep, limit: Limit = 100, offset: Offset = 0) -> list[ModelRead]:
    records = models.list_models(session, limit=limit, offset=offset)
    aliases = models.aliases_of(session, model_ids=[r.id for r in records])
    return [_with_aliases(ModelRead.model_validate(r), aliases[r.id]) for r in records]


@router.get("/aliases/{alias}", response_model=ModelDetail, responses=documented(404))
def get_model_by_alias(alias: str, session: SessionDep) -> ModelRead:
    return _read(session, models.resolve_alias(session, alias=alias), ModelDetail)


@router.get("/{model_id}", response_model=ModelDetail, responses=documented(404))
def get_model(model_id: IdPath, session: SessionDep) -> ModelRead:
    return _read(session, models.get_model(session, model_id=model_id), ModelDetail)


@router.post("/{model_id}/alias", response_model=ModelDetail, dependencies=[OPERATE], responses=documented(404, 409))
def set_alias(model_id: IdPath, request: AliasRequest, session: SessionDep) -> ModelRead:
    """Point an alias (e.g. "champion") at this model; it moves from whichever model had it."""
    return _read(session, models.set_alias(session, model_id=model_id, alias=request.alias), ModelDetail)


@router.delete("/{model_id}", status_code=204, dependencies=[ADMIN], responses=documented(404, 409))
def delete_model(model_id: IdPath, session: SessionDep) -> Response:
    """Remove the model's row, its aliases and its weights file; 409 while it is training."""
    models.delete_model(session, model_id=model_id)
    return Response(status_code=204)
