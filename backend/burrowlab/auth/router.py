"""``/api/auth/whoami`` for any token; ``/api/tokens`` (list, create, revoke) for admins."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Request

from burrowlab.api_types import IdPath
from burrowlab.auth import service as tokens
from burrowlab.auth.deps import ADMIN, Principal, require
from burrowlab.auth.models import Scope
from burrowlab.auth.schemas import TokenCreate, TokenCreated, TokenRead, WhoAmI
from burrowlab.deps import SessionDep
from burrowlab.errors import API_RESPONSES, documented

router = APIRouter(tags=["auth"], responses=API_RESPONSES)


@router.get("/api/auth/whoami", response_model=WhoAmI)
def whoami(request: Request, principal: Annotated[Principal, require(Scope.read)]) -> WhoAmI:
    """The token's holder and scope (when auth is off: anonymous, with every scope)."""
    return WhoAmI(
        name=principal.name,
        scope=principal.scope,
        token_id=principal.token_id,
        auth_enabled=request.app.state.auth.enabled,
    )


@router.get("/api/tokens", response_model=list[TokenRead], dependencies=[ADMIN])
def list_tokens(session: SessionDep, include_revoked: bool = False) -> list[TokenRead]:
    return [TokenRead.model_validate(t) for t in tokens.list_tokens(session, include_revoked=include_revoked)]


@router.post("/api/tokens", status_code=201, response_model=TokenCreated, dependencies=[ADMIN])
def create_token(request: TokenCreate, session: SessionDep) -> TokenCreated:
    """A new token; its secret is in this response only."""
    row, secret = tokens.create_token(session, name=request.name, scope=request.scope)
    return TokenCreated(**TokenRead.model_validate(row).model_dump(), token=secret)


@router.delete("/api/tokens/{token_id}", response_model=TokenRead, dependencies=[ADMIN], responses=documented(404))
def revoke_token(token_id: IdPath, session: SessionDep) -> TokenRead:
    """Revoke a token: it stops working at once (the row stays, for the record)."""
    return TokenRead.model_validate(tokens.revoke_token(session, token_id=token_id))
