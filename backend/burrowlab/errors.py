"""Domain errors carry their HTTP status; one handler renders them as ``{"detail": ...}``."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse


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
