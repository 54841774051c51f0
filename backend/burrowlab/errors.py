"""Domain errors carry their HTTP status; one handler renders them as ``{"detail": ...}``."""

from __future__ import annotations

import logging
import math
import uuid
from collections.abc import Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse
from pydantic import BaseModel
from sqlalchemy.exc import OperationalError

from burrowlab.db import storage_fault

log = logging.getLogger(__name__)


class ErrorBody(BaseModel):
    """Every error answer: a message, or (422) a list of problems, each naming its field in ``loc``."""

    detail: str | list[dict[str, Any]]


RESPONSE_DESCRIPTIONS = {
    401: "no valid token",
    403: "the token's scope does not allow this",
    404: "no such object",
    409: "not possible in the object's or the robot's current state",
    503: "storage (or the 3D view) is unavailable; nothing was stored",
}


def documented(*codes: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` for these error codes, with the error body's schema. Errors are JSON also on routes
    that answer HTML or CSV, so the JSON content is named explicitly (FastAPI would use the route's type)."""
    json_body = {"application/json": {"schema": {"$ref": "#/components/schemas/ErrorBody"}}}
    return {
        code: {"description": RESPONSE_DESCRIPTIONS[code], "model": ErrorBody, "content": json_body} for code in codes
    }


API_RESPONSES = documented(401, 403, 503)  # what any API route can answer besides its own


class DomainError(Exception):
    status_code = 400

    def __init__(self, detail: str) -> None:
        super().__init__(detail)
        self.detail = detail


class NotFound(DomainError):
    status_code = 404


class Conflict(DomainError):
    status_code = 409


class Unavailable(DomainError):
    status_code = 503


class Invalid(DomainError):
    """Input that passed schema validation but makes no sense together (rendered like FastAPI's 422)."""

    status_code = 422

    def __init__(self, detail: str, *, loc: tuple[str | int, ...] = ("body",)) -> None:
        super().__init__(detail)
        self.loc = loc


def install_error_handlers(app: FastAPI) -> None:
    @app.exception_handler(DomainError)
    async def _render(_request: Request, exc: DomainError) -> JSONResponse:
        if isinstance(exc, Invalid):
            body = {"detail": [{"loc": list(exc.loc), "msg": exc.detail, "type": "value_error"}]}
        else:
            body = {"detail": exc.detail}
        return JSONResponse(status_code=exc.status_code, content=body)


def install_fault_handlers(app: FastAPI) -> None:
    """503 for storage faults, a bare 500 for anything else: both logged in full, neither with a traceback."""

    @app.exception_handler(OperationalError)
    async def _database(_request: Request, exc: OperationalError) -> JSONResponse:
        return _unavailable(exc)

    @app.exception_handler(OSError)
    async def _files(_request: Request, exc: OSError) -> JSONResponse:
        if storage_fault(exc) is None:
            return _internal(exc)
        return _unavailable(exc)

    @app.exception_handler(Exception)
    async def _anything(_request: Request, exc: Exception) -> JSONResponse:
        return _internal(exc)


def _unavailable(exc: BaseException) -> JSONResponse:
    message = storage_fault(exc) or "storage is unavailable"
    log.error("storage fault: %s (%s: %s)", message, type(exc).__name__, exc)
    detail = f"{message}; this request stored nothing (each request is one transaction)"
    return JSONResponse(status_code=503, content={"detail": detail}, headers={"Retry-After": "30"})


def _internal(exc: BaseException) -> JSONResponse:
    error_id = uuid.uuid4().hex[:12]
    log.error("internal error %s", error_id, exc_info=exc)
    return JSONResponse(status_code=500, content={"detail": f"internal error (logged as {error_id})"})


def _json_safe(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)  # NaN and Infinity are not JSON: echo them as text
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if value is None or isinstance(value, str | int | float | bool):
        return value
    return str(value)


def validation_details(errors: Sequence[Any]) -> list[dict[str, Any]]:
    """FastAPI's 422 body, made JSON-safe; an unknown batch strategy is reported at its field."""
    details = []
    for error in errors:
        loc = list(error.get("loc", ()))
        if error.get("type") == "invalid_strategy":
            loc = [*loc, "strategy"]
        detail = {"loc": loc, "msg": error.get("msg", ""), "type": error.get("type", "")}
        if "input" in error:
            detail["input"] = _json_safe(error["input"])
        details.append(detail)
    return details
