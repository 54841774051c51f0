"""Tasks for the engine tests; workers import them by name, like the real ones."""

from __future__ import annotations

import time


def quick(context, payload):
    for i in range(3):
        context.report((i + 1) / 3, step=f"part {i + 1}", value=float(i))
    return {"echo": payload}


def fails(context, payload):
    context.report(0.5, step="halfway")
    raise ValueError(f"bad payload {payload!r}")


def cooperative(context, payload):
    """Runs until cancelled, checking the flag as a training loop does."""
    deadline = time.monotonic() + payload
    while time.monotonic() < deadline:
        context.raise_if_cancelled()
        time.sleep(0.05)
    return "ran out of time"


def stubborn(context, payload):
    """Ignores its cancel flag (a task stuck in native code)."""
    context.report(0.1, step="stuck")
    time.sleep(payload)
    return "finished anyway"


def dies_on_first_attempt(context, payload):
    """Says which process it runs in, then works for ``payload`` seconds on its first attempt (long enough for the
    test to kill that worker) and returns at once on any later one."""
    import os

    context.report(0.1, step=f"pid {os.getpid()}")
    if context.address.attempt == 1:
        deadline = time.monotonic() + payload
        while time.monotonic() < deadline:
            context.raise_if_cancelled()
            time.sleep(0.05)
    return {"attempt": context.address.attempt}
