from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, StringConstraints

from burrowlab.auth.models import Scope
from burrowlab.timeutil import UtcDateTime

TokenName = Annotated[str, StringConstraints(strip_whitespace=True, min_length=1, max_length=100)]


class TokenCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: TokenName = Field(description="who or what holds the token, e.g. alice or the lab's cron job")
    scope: Scope


class TokenRead(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    name: str
    scope: Scope
    created_at: UtcDateTime
    revoked_at: UtcDateTime | None


class TokenCreated(TokenRead):
    token: str = Field(description="the secret: shown this once, stored only as its SHA-256")


class WhoAmI(BaseModel):
    name: str
    scope: Scope
    token_id: int | None
    auth_enabled: bool
