"""Tokens: create (the secret is returned once and stored only as its SHA-256), look up, list, revoke.

SHA-256 without a salt is enough here because the secrets are 256 random bits, not passwords: there is no
dictionary to try, so a slow hash would only slow down every request.
"""

from __future__ import annotations

import hashlib
import secrets

from sqlalchemy import select
from sqlalchemy.orm import Session

from burrowlab.auth.models import ApiToken, Scope
from burrowlab.errors import NotFound
from burrowlab.timeutil import utcnow

TOKEN_PREFIX = "blt_"


def digest(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def create_token(session: Session, *, name: str, scope: Scope) -> tuple[ApiToken, str]:
    secret = TOKEN_PREFIX + secrets.token_urlsafe(32)
    row = ApiToken(name=name, scope=scope, token_sha256=digest(secret))
    session.add(row)
    session.flush()
    return row, secret


def authenticate(session: Session, token: str) -> ApiToken | None:
    """The live token with this secret, or None."""
    if not token.startswith(TOKEN_PREFIX) or len(token) > 200:
        return None
    row = session.scalars(select(ApiToken).where(ApiToken.token_sha256 == digest(token))).one_or_none()
    if row is None or row.revoked_at is not None:
        return None
    return row


def list_tokens(session: Session, *, include_revoked: bool = False) -> list[ApiToken]:
    query = select(ApiToken).order_by(ApiToken.id)
    if not include_revoked:
        query = query.where(ApiToken.revoked_at.is_(None))
    return list(session.scalars(query))


def revoke_token(session: Session, *, token_id: int) -> ApiToken:
    row = session.get(ApiToken, token_id)
    if row is None:
        raise NotFound(f"token {token_id} does not exist")
    if row.revoked_at is None:
        row.revoked_at = utcnow()
    return row
