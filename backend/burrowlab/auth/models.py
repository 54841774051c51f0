from __future__ import annotations

import enum
from datetime import datetime

from sqlalchemy import func
from sqlalchemy.orm import Mapped, mapped_column

from burrowlab.db import Base, status_column


class Scope(enum.StrEnum):
    """What a token may do. Each scope includes the ones before it: admin can operate, operate can read."""

    read = "read"  # see everything, download data
    operate = "operate"  # schedule, pause/resume/abort, train, plan, execute, e-stop
    admin = "admin"  # delete, calibrations, reboot, tokens

    @property
    def rank(self) -> int:
        return list(Scope).index(self)

    def allows(self, needed: Scope) -> bool:
        return self.rank >= needed.rank


class ApiToken(Base):
    """A bearer token. Only its SHA-256 is stored: the token itself is shown once, when it is created."""

    __tablename__ = "api_tokens"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column()
    scope: Mapped[Scope] = status_column(Scope, Scope.read)
    token_sha256: Mapped[str] = mapped_column(unique=True)
    created_at: Mapped[datetime] = mapped_column(server_default=func.current_timestamp())
    revoked_at: Mapped[datetime | None] = mapped_column()
