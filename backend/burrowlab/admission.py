"""Admission control for requests that change things: at most ``limit`` at once, the rest wait in line.

Why: a sync endpoint runs in anyio's thread pool (40 threads), and so does the validation of its response. When a
burst of writes (64 plan requests, say) fills every thread with a request waiting for the database's single
writer, the writer that holds it cannot get a thread to finish its response and commit: everybody waits until
the busy timeout and fails. Waiting here, in the event loop, costs no thread. Reads are never held back, and the
emergency stop never waits in line.
"""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

Scope = MutableMapping[str, Any]
ASGIApp = Callable[[Scope, Callable[[], Awaitable[Any]], Callable[[Any], Awaitable[None]]], Awaitable[None]]

READ_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
NEVER_QUEUED = frozenset({"/api/robot/estop"})


class WriteAdmission:
    def __init__(self, app: ASGIApp, *, limit: int) -> None:
        self.app = app
        self.limit = limit
        self._slots: asyncio.Semaphore | None = None  # made on first use, inside the server's event loop

    async def __call__(self, scope: Scope, receive, send) -> None:  # type: ignore[no-untyped-def]
        if scope["type"] != "http" or scope["method"] in READ_METHODS or scope["path"] in NEVER_QUEUED:
            await self.app(scope, receive, send)
            return
        if self._slots is None:
            self._slots = asyncio.Semaphore(self.limit)
        async with self._slots:
            await self.app(scope, receive, send)
