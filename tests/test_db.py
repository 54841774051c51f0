"""The SQLite write gate: one writing transaction at a time, released on commit and on rollback; a writer that
waits too long gets the 'database is locked' error the API turns into a 503."""

from __future__ import annotations

import threading
import time

import pytest
from burrowlab.db import make_engine, make_sessionmaker
from burrowlab.trials.models import Batch
from sqlalchemy import select
from sqlalchemy.exc import OperationalError


def new_batch() -> Batch:
    return Batch(seed=0, count=1, duration_s=1, rate_hz=1, params={})


@pytest.fixture
def sessions(data_dir):
    engine = make_engine(f"sqlite:///{data_dir / 'burrowlab.db'}", busy_timeout_ms=500)
    yield make_sessionmaker(engine)
    engine.dispose()


def test_writers_take_turns_and_readers_do_not_wait(sessions):
    first_wrote, second_done = threading.Event(), threading.Event()
    order: list[str] = []

    def first():
        with sessions.begin() as session:
            session.add(new_batch())
            session.flush()
            first_wrote.set()
            time.sleep(0.3)
            order.append("first commits")

    def second():
        first_wrote.wait()
        with sessions.begin() as session:
            session.add(new_batch())
            session.flush()
            order.append("second wrote")
        second_done.set()

    threads = [threading.Thread(target=first), threading.Thread(target=second)]
    for thread in threads:
        thread.start()
    first_wrote.wait()
    with sessions() as session:  # a read while the first holds the gate
        started = time.monotonic()
        session.scalars(select(Batch)).all()
        assert time.monotonic() - started < 0.2
    for thread in threads:
        thread.join()
    assert order == ["first commits", "second wrote"]


def test_a_rollback_releases_the_gate(sessions):
    with pytest.raises(RuntimeError), sessions.begin() as session:
        session.add(new_batch())
        session.flush()
        raise RuntimeError("changed my mind")
    with sessions.begin() as session:  # would wait and fail if the gate were still held
        session.add(new_batch())


def test_a_writer_waiting_past_the_timeout_gets_database_is_locked(sessions):
    holding = threading.Event()
    done = threading.Event()

    def hold():
        with sessions.begin() as session:
            session.add(new_batch())
            session.flush()
            holding.set()
            done.wait(5)

    thread = threading.Thread(target=hold)
    thread.start()
    holding.wait()
    try:
        with pytest.raises(OperationalError, match="database is locked"), sessions.begin() as session:
            session.add(new_batch())
            session.flush()
    finally:
        done.set()
        thread.join()
