"""Who is asking, and may they: ``Depends(require(Scope.operate))`` on a route, or ``authorize`` in a stream.

A token comes as ``Authorization: Bearer <token>``. GET requests and the WebSocket may also carry it as
``?access_token=`` because browsers cannot set headers on links, iframes, ``EventSource`` or ``WebSocket``;
changes always need the header, so a link can never move the robot. The access log redacts the parameter.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass
from typing import Any

from fastapi import Depends, HTTPException, Request
from fastapi.security import HTTPBearer
from starlette.requests import HTTPConnection

from burrowlab.auth import service as tokens
from burrowlab.auth.models import Scope

TOKEN_QUERY = "access_token"
bearer_scheme = HTTPBearer(auto_error=False, description="a token from `burrowlab token create`")


@dataclass(frozen=True)
class Principal:
    name: str
    scope: Scope
    token_id: int | None  # None when auth is off


ANONYMOUS = Principal(name="anonymous (auth off)", scope=Scope.admin, token_id=None)


class AuthError(Exception):
    def __init__(self, status_code: int, detail: str) -> None:
        super().__init__(detail)
        self.status_code = status_code
        self.detail = detail


def presented_token(connection: HTTPConnection) -> str | None:
    header = connection.headers.get("authorization")
    if header is not None:
        scheme, _, value = header.partition(" ")
        return value.strip() if scheme.lower() == "bearer" else ""
    if connection.scope["type"] == "websocket" or connection.scope.get("method") in ("GET", "HEAD"):
        return connection.query_params.get(TOKEN_QUERY)
    return None


def authorize(connection: HTTPConnection, needed: Scope) -> Principal:
    """The caller, if their token allows ``needed``; else AuthError 401 (no valid token) or 403 (too weak)."""
    if not connection.app.state.auth.enabled:
        return ANONYMOUS
    token = presented_token(connection)
    if not token:
        raise AuthError(401, "a token is needed: send 'Authorization: Bearer <token>' (see `burrowlab token create`)")
    with connection.app.state.sessions() as session:
        row = tokens.authenticate(session, token)
        principal = None if row is None else Principal(name=row.name, scope=row.scope, token_id=row.id)
    if principal is None:
        raise AuthError(401, "the token is not valid (unknown or revoked)")
    if not principal.scope.allows(needed):
        raise AuthError(403, f"this needs the {needed} scope; token {principal.name!r} has {principal.scope}")
    return principal


def require(needed: Scope) -> Any:
    """A dependency that admits callers whose token allows ``needed`` and returns who they are."""

    def dependency(request: Request, _credentials: Any = Depends(bearer_scheme)) -> Principal:
        cached = getattr(request.state, "principal", None)
        if cached is not None and cached.scope.allows(needed):
            return cached
        try:
            principal = authorize(request, needed)
        except AuthError as error:
            headers = {"WWW-Authenticate": "Bearer"} if error.status_code == 401 else None
            raise HTTPException(status_code=error.status_code, detail=error.detail, headers=headers) from None
        request.state.principal = principal
        return principal

    dependency.__name__ = f"require_{needed}"
    return Depends(dependency)


READ = require(Scope.read)
OPERATE = require(Scope.operate)
ADMIN = require(Scope.admin)

_TOKEN_IN_URL = re.compile(rf"({TOKEN_QUERY}=)[^&\s\"]+")


class RedactTokens(logging.Filter):
    """Keeps tokens sent as ``?access_token=`` out of the access log."""

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.args, tuple):
            record.args = tuple(_TOKEN_IN_URL.sub(r"\1***", a) if isinstance(a, str) else a for a in record.args)
        return True


REDACT_TOKENS = RedactTokens()  # one instance, so that adding it at every start-up adds it once
