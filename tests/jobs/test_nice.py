"""Tasks run niced as their worker's environment says, so that on the robot's machine the trial runner keeps its
rate (bench/load.py measures it); the API process itself is never niced."""

from __future__ import annotations

import os
import threading

from burrowlab.app import worker_environment
from burrowlab.jobs import context


def niceness_in_a_thread(monkeypatch, value: str | None) -> int:
    if value is None:
        monkeypatch.delenv(context.TASK_NICE_ENV, raising=False)
    else:
        monkeypatch.setenv(context.TASK_NICE_ENV, value)
    seen: list[int] = []

    def task_thread():
        context._be_nice()
        seen.append(os.getpriority(os.PRIO_PROCESS, threading.get_native_id()))

    thread = threading.Thread(target=task_thread)
    thread.start()
    thread.join()
    return seen[0]


def test_a_task_thread_is_niced_as_asked_and_the_caller_is_not(monkeypatch):
    own = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
    assert niceness_in_a_thread(monkeypatch, "10") == max(own, 10)
    assert niceness_in_a_thread(monkeypatch, None) == own
    assert os.getpriority(os.PRIO_PROCESS, threading.get_native_id()) == own


def test_the_embedded_workers_are_told_to_be_nice():
    env = worker_environment(threads=1, nice=10)
    assert env[context.TASK_NICE_ENV] == "10" and env["OMP_NUM_THREADS"] == "1"
