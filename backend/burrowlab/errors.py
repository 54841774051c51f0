"""Domain errors carry their HTTP status; one handler renders them as ``{"detail": ...}``."""

from __future__ import annotations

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
