"""The declarative base, the engine (SQLite with WAL, busy timeout and foreign keys) and migrations."""

from __future__ import annotations

import enum
import errno
import sqlite3
import threading
from pathlib import Path
from typing import Any

from alembic import command
from alembic.config import Config
from sqlalchemy import Enum, MetaData, create_engine, event
from sqlalchemy.engine import Engine
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import DeclarativeBase, mapped_column, sessionmaker

NAMING_CONVENTION = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}

REPO_ROOT = Path(__file__).resolve().parents[2]
ALEMBIC_DIR = REPO_ROOT / "alembic"


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING_CONVENTION)


def status_column(states: type[enum.Enum], default: enum.Enum, **options: Any) -> Any:
    """A state stored as its name in a short string column (portable; checked on write)."""
    return mapped_column(Enum(states, native_enum=False, length=16, validate_strings=True), default=default, **options)


WRITES = ("INSERT", "UPDATE", "DELETE", "REPLACE")


class WriteGate:
    """One writing transaction at a time in this process, waiting in line in Python.

    SQLite has one writer. When many threads want to write at once, its busy handler has each poll and sleep (up
    to 100 ms a try): under a burst (64 plan requests, say) most of the time goes to sleeping and the unlucky ones
    time out. Behind this gate a writer waits on a lock instead, and starts the moment the one before commits.
    Reads never wait (WAL). A transaction enters at its first write and leaves when it commits or rolls back.
    """

    def __init__(self, timeout_s: float) -> None:
        self.timeout_s = timeout_s
        self._lock = threading.Lock()

    def install(self, engine: Engine) -> None:
        event.listen(engine, "before_cursor_execute", self._before_execute)
        event.listen(engine, "commit", self._leave)
        event.listen(engine, "rollback", self._leave)
        event.listen(engine.pool, "checkin", lambda _dbapi, record: self._release(record.info))

    def _before_execute(self, connection, _cursor, statement, parameters, _context, _many) -> None:  # type: ignore[no-untyped-def]
        if connection.info.get("write_gate") or not statement.lstrip()[:7].upper().startswith(WRITES):
            return
        if not self._lock.acquire(timeout=self.timeout_s):
            reason = sqlite3.OperationalError(f"database is locked (waited {self.timeout_s:g} s for other writers)")
            raise OperationalError(statement, parameters, reason)
        connection.info["write_gate"] = True

    def _leave(self, connection) -> None:  # type: ignore[no-untyped-def]
        self._release(connection.info)

    def _release(self, info: dict) -> None:
        if info.pop("write_gate", False):
            self._lock.release()


# What the database driver says, and what the user is told. The text of the error itself (SQL, paths) is logged,
# never sent: an error body must not describe the server's insides.
STORAGE_FAULTS = (
    (("database or disk is full", "no space left", "could not extend file"), "the disk holding the database is full"),
    (("readonly", "read-only"), "the database is read-only (is the data directory mounted read-only?)"),
    (("disk i/o error",), "the database's disk reported an I/O error"),
    (("database is locked", "could not obtain lock"), "the database is busy; retry in a moment"),
)
FILE_FAULTS = {
    errno.ENOSPC: "the data disk is full",
    errno.EDQUOT: "the data disk's quota is used up",
    errno.EROFS: "the data directory is read-only",
}


def storage_fault(error: BaseException) -> str | None:
    """What is wrong with the storage, if this error says so; None for any other error."""
    if isinstance(error, OperationalError):
        text = str(error.orig).lower()
        for needles, message in STORAGE_FAULTS:
            if any(needle in text for needle in needles):
                return message
        return "the database is unavailable"
    if isinstance(error, OSError) and error.errno in FILE_FAULTS:
        return FILE_FAULTS[error.errno]
    return None


def make_engine(url: str, *, busy_timeout_ms: int = 5000) -> Engine:
    is_sqlite = url.startswith("sqlite")
    if is_sqlite and ":///" in url and not url.endswith(":memory:"):
        Path(url.split(":///", 1)[1]).parent.mkdir(parents=True, exist_ok=True)
    # SQLite connections are file handles: enough that every request thread (anyio runs up to 40) and the
    # runner, recorder and loop driver get one without waiting for another to finish.
    options: dict[str, Any] = {"connect_args": {"check_same_thread": False}, "pool_size": 20, "max_overflow": 40}
    engine = create_engine(url, **(options if is_sqlite else {}))
    if is_sqlite:

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_connection, _record) -> None:  # type: ignore[no-untyped-def]
            cursor = dbapi_connection.cursor()
            cursor.execute("PRAGMA journal_mode=WAL")
            cursor.execute(f"PRAGMA busy_timeout={int(busy_timeout_ms)}")
            cursor.execute("PRAGMA foreign_keys=ON")
            cursor.execute("PRAGMA synchronous=NORMAL")  # with WAL: durable at checkpoints, never corrupt
            cursor.close()

        WriteGate(timeout_s=busy_timeout_ms / 1000).install(engine)

    return engine


def make_sessionmaker(engine: Engine) -> sessionmaker:
    return sessionmaker(bind=engine, expire_on_commit=False)


def alembic_config(url: str) -> Config:
    config = Config()
    config.set_main_option("script_location", str(ALEMBIC_DIR))
    config.set_main_option("sqlalchemy.url", url)
    return config


def migrate(url: str) -> None:
    """Bring the schema to the newest migration; the only way the schema is ever built."""
    command.upgrade(alembic_config(url), "head")
