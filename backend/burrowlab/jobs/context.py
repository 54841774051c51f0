"""What a task sees of its job while it runs in a Dask worker: report progress, notice a cancel.

Reports travel as worker events on the engine's topic (``Worker.log_event``); the API process turns them into
rows. The cancel flag is a ``distributed.Event`` that the API sets; ``raise_if_cancelled`` looks at it at most
every ``CHECK_INTERVAL_S``, so tasks may call it as often as they like.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
from dataclasses import dataclass
from typing import Any

CHECK_INTERVAL_S = 0.5


class JobCancelled(Exception):
    """Raised inside a task when its job was cancelled; the job ends ``cancelled``."""


class WorkerLost(Exception):
    """This attempt already started once, on a worker that died, and the scheduler sent it again.

    Dask would quietly run a task again when its worker dies; a job runs each attempt at most once instead, and
    the engine decides whether a new attempt is wanted.
    """


@dataclass(frozen=True)
class JobAddress:
    job_id: int
    attempt: int
    topic: str
    cancel_event: str
    started_event: str


class JobContext:
    def __init__(self, address: JobAddress) -> None:
        self.address = address
        self._last_check = 0.0
        self._cancelled = False

    def _emit(self, message: dict[str, Any]) -> None:
        from distributed import get_worker

        get_worker().log_event(
            self.address.topic, {"job_id": self.address.job_id, "attempt": self.address.attempt, **message}
        )

    def started(self) -> None:
        self._emit({"type": "started"})

    def report(self, progress: float, *, step: str | None = None, **metrics: float) -> None:
        clean = {k: float(v) for k, v in metrics.items()}
        self._emit(
            {"type": "progress", "progress": min(1.0, max(0.0, float(progress))), "step": step, "metrics": clean}
        )
        self.raise_if_cancelled()

    def raise_if_cancelled(self) -> None:
        now = time.monotonic()
        if not self._cancelled and now - self._last_check >= CHECK_INTERVAL_S:
            from distributed import Event

            self._last_check = now
            self._cancelled = Event(self.address.cancel_event).is_set()
        if self._cancelled:
            raise JobCancelled(f"job {self.address.job_id} was cancelled")


TASK_NICE_ENV = "BURROWLAB_TASK_NICE"


def _be_nice() -> None:
    """Lower this thread's priority (Linux nices threads one by one) as the worker's environment asks: on the
    robot's own machine the trial runner must keep its rate while jobs compute."""
    nice = int(os.environ.get(TASK_NICE_ENV, "0") or 0)
    if nice > 0 and hasattr(os, "setpriority"):
        with contextlib.suppress(OSError):
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), nice)


def run_job(address: JobAddress, task, payload: Any) -> Any:  # type: ignore[no-untyped-def]
    """The function Dask runs: claim the attempt, announce the start, then hand the task its context."""
    from distributed import Event

    _be_nice()
    claimed = Event(address.started_event)
    if claimed.is_set():
        raise WorkerLost(f"job {address.job_id} attempt {address.attempt} was cut off: the worker running it died")
    claimed.set()
    context = JobContext(address)
    context.started()
    context.raise_if_cancelled()
    return task(context, payload)
