"""The runner: order, pacing, commits as it goes, queue control, faults and restarts."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from burrowlab.db import make_engine, make_sessionmaker
from burrowlab.hardware.protocol import RobotFault
from burrowlab.hardware.simulated import SimulatedRobot
from burrowlab.trials import service as trials
from burrowlab.trials.models import Sample, Trial, TrialStatus
from burrowlab.trials.runner import TrialRunner
from burrowlab.trials.schemas import RandomBatch, SinusoidBatch
from sqlalchemy import func, select, update

from tests.conftest import wait_for, wait_until_finished
from tests.trials.test_api import post_batch


@pytest.fixture
def sessions(data_dir):
    engine = make_engine(f"sqlite:///{data_dir / 'burrowlab.db'}")
    yield make_sessionmaker(engine)
    engine.dispose()


def queue(sessions, request) -> list[int]:
    with sessions.begin() as session:
        batch = trials.create_batch(session, request=request)
        return trials.trial_ids_of(session, batch_id=batch.id)


class FailingRobot(SimulatedRobot):
    """A simulator whose servo bus dies after a number of reads in one trial."""

    def __init__(self, fail_after_reads: int) -> None:
        super().__init__(speed=0)
        self.fail_after_reads = fail_after_reads
        self.reads = 0
        self.ended = 0

    def start_trial(self, *, seed: int, rate_hz: float) -> None:
        self.reads = 0
        super().start_trial(seed=seed, rate_hz=rate_hz)

    def read(self):
        self.reads += 1
        if self.reads > self.fail_after_reads:
            raise RobotFault("motor pitch_3 (id 7) stopped answering")
        return super().read()

    def end_trial(self) -> None:
        self.ended += 1
        super().end_trial()


def test_trials_run_one_at_a_time_in_order(sessions):
    ids = queue(sessions, RandomBatch(strategy="random", count=3, duration_s=3))
    ids += queue(sessions, SinusoidBatch(strategy="sinusoid", count=2, duration_s=3))
    runner = TrialRunner(sessions=sessions, robot=SimulatedRobot(speed=0))
    assert runner.run_pending() == 5
    with sessions() as session:
        rows = session.scalars(select(Trial).order_by(Trial.id)).all()
    assert [r.id for r in rows] == ids
    assert all(r.status == TrialStatus.succeeded and r.n_samples == 8 for r in rows)
    for earlier, later in itertools.pairwise(rows):
        assert earlier.finished_at <= later.started_at


def test_a_robot_fault_fails_the_trial_keeps_its_samples_and_the_queue_goes_on(sessions):
    ids = queue(sessions, RandomBatch(strategy="random", count=2, duration_s=10))
    robot = FailingRobot(fail_after_reads=7)
    runner = TrialRunner(sessions=sessions, robot=robot)
    runner.run_pending()
    with sessions() as session:
        first, second = (session.get(Trial, i) for i in ids)
        stored = session.scalar(select(func.count()).where(Sample.trial_id == first.id))
    assert first.status == TrialStatus.failed and "pitch_3" in first.exit_reason
    assert first.n_samples == stored == 7
    assert second.status == TrialStatus.failed  # the same dead servo
    assert robot.ended == 2  # the robot was told to stop after each


def test_an_internal_error_fails_the_trial_with_its_reason(sessions):
    class Broken(SimulatedRobot):
        def read(self):
            raise ZeroDivisionError("boom")

    (trial_id,) = queue(sessions, RandomBatch(strategy="random", count=1, duration_s=1))
    TrialRunner(sessions=sessions, robot=Broken(speed=0)).run_pending()
    with sessions() as session:
        trial = session.get(Trial, trial_id)
    assert trial.status == TrialStatus.failed and "ZeroDivisionError" in trial.exit_reason


def test_heights_use_the_active_calibration(client):
    created = client.post("/api/calibrations", json={"name": "lab fit", "k": 7000}).json()
    batch = post_batch(client, strategy="random", count=1, duration_s=2)
    (trial,) = wait_until_finished(client, batch["trial_ids"])
    assert trial["calibration_id"] == created["id"]
    for sample in client.get(f"/api/trials/{trial['id']}/samples").json()["samples"]:
        norm = np.linalg.norm([sample[f"b_mid_{a}"] for a in "xyz"])
        assert sample["height_mid_cm"] == pytest.approx(7000 / norm)


def test_samples_are_committed_while_the_trial_runs(make_client):
    client = make_client(sim_speed=20.0, flush_interval_s=0.2)  # a 60 s trial takes 3 s
    batch = post_batch(client, strategy="sinusoid", count=1, duration_s=60)
    trial_id = batch["trial_ids"][0]
    partial = wait_for(lambda: (t := client.get(f"/api/trials/{trial_id}").json())["n_samples"] > 0 and t)
    assert partial["status"] == "running" and partial["n_samples"] < 152
    assert len(client.get(f"/api/trials/{trial_id}/samples").json()["samples"]) >= partial["n_samples"]
    (done,) = wait_until_finished(client, [trial_id])
    assert done["n_samples"] == 152


def test_pause_takes_effect_after_the_current_trial_and_resume_carries_on(make_client):
    client = make_client(sim_speed=30.0)  # 15 s trials take 0.5 s
    batch = post_batch(client, strategy="random", count=3, duration_s=15)
    first, second, third = batch["trial_ids"]
    wait_for(lambda: client.get("/api/queue").json()["current_trial_id"] == first)
    paused = client.post("/api/queue/pause").json()
    assert paused["state"] == "paused" and paused["current_trial_id"] == first
    wait_until_finished(client, [first])
    wait_for(lambda: client.get("/api/queue").json()["current_trial_id"] is None)
    queue_now = client.get("/api/queue").json()
    assert queue_now["state"] == "paused" and queue_now["current_trial_id"] is None and queue_now["queued"] == 2
    assert queue_now["estop"] is False and queue_now["pause_reason"] is None
    assert client.get(f"/api/trials/{second}").json()["status"] == "queued"
    assert client.post("/api/queue/resume").json()["state"] in {"idle", "running"}
    trials_done = wait_until_finished(client, [second, third])
    assert all(t["status"] == "succeeded" for t in trials_done)
    assert client.get("/api/queue").json()["state"] == "idle"


def test_abort_ends_the_current_trial_keeps_its_samples_and_moves_on(make_client):
    client = make_client(sim_speed=10.0, flush_interval_s=0.1)  # a 600 s trial would take a minute
    batch = post_batch(client, strategy="sinusoid", count=2, duration_s=600, rate_hz=5)
    long_trial, next_trial = batch["trial_ids"]
    wait_for(lambda: client.get(f"/api/trials/{long_trial}").json()["n_samples"] >= 3)
    assert client.post("/api/queue/abort").json() == {"aborted_trial_id": long_trial}
    (aborted,) = wait_until_finished(client, [long_trial], timeout_s=10)
    assert aborted["status"] == "aborted" and aborted["exit_reason"] == "aborted by user"
    stored = client.get(f"/api/trials/{long_trial}/samples").json()["samples"]
    assert len(stored) == aborted["n_samples"] >= 3
    wait_for(lambda: client.get("/api/queue").json()["current_trial_id"] == next_trial)
    client.post("/api/queue/pause")
    client.post("/api/queue/abort")
    wait_until_finished(client, [next_trial], timeout_s=10)
    response = client.post("/api/queue/abort")
    assert response.status_code == 409 and "no trial is running" in response.json()["detail"]


def test_a_trial_cut_off_by_a_crash_is_failed_on_restart_and_the_queue_resumes(sessions, make_client):
    ids = queue(sessions, RandomBatch(strategy="random", count=2, duration_s=3))
    # What a kill leaves behind: the first trial marked running with some committed samples.
    runner = TrialRunner(sessions=sessions, robot=SimulatedRobot(speed=0))
    runner.run_next()
    with sessions.begin() as session:
        session.execute(update(Trial).where(Trial.id == ids[0]).values(status=TrialStatus.running))
        session.execute(Sample.__table__.delete().where(Sample.trial_id == ids[0], Sample.seq >= 4))
        session.execute(update(Trial).where(Trial.id == ids[0]).values(n_samples=4))
    client = make_client()
    crashed, following = wait_until_finished(client, ids)
    assert crashed["status"] == "failed" and "interrupted" in crashed["exit_reason"]
    assert len(client.get(f"/api/trials/{ids[0]}/samples").json()["samples"]) == 4
    assert following["status"] == "succeeded" and following["n_samples"] == 8


def test_the_runner_survives_a_database_it_cannot_use(sessions, monkeypatch):
    runner = TrialRunner(sessions=sessions, robot=SimulatedRobot(speed=0), poll_s=0.01)
    calls = {"n": 0}
    real_claim = runner._claim

    def flaky_claim():
        calls["n"] += 1
        if calls["n"] == 1:
            raise RuntimeError("database is locked")
        return real_claim()

    monkeypatch.setattr("burrowlab.trials.runner.RETRY_S", 0.01)
    monkeypatch.setattr(runner, "_claim", flaky_claim)
    runner.start()
    try:
        (trial_id,) = queue(sessions, RandomBatch(strategy="random", count=1, duration_s=1))

        def finished():
            with sessions() as session:
                return session.get(Trial, trial_id).status == TrialStatus.succeeded

        wait_for(finished)
    finally:
        runner.stop()
    assert calls["n"] > 1


def test_a_disk_that_fills_during_a_trial_fails_it_keeps_its_samples_and_holds_the_queue(make_client, monkeypatch):
    """The trial ends failed "storage failed: ..." once its end can be stored, with every sample it measured; no
    other trial starts meanwhile (it could not be recorded), and the queue says why."""
    import sqlite3

    from sqlalchemy import event

    monkeypatch.setattr("burrowlab.trials.runner.RETRY_S", 0.05)
    client = make_client(sim_speed=1.0, flush_interval_s=0.2)
    first, second = post_batch(client, strategy="random", count=2, duration_s=3, rate_hz=10)["trial_ids"]
    wait_for(lambda: client.get(f"/api/trials/{first}").json()["n_samples"] >= 5)
    engine = client.app.state.sessions.kw["bind"]
    with engine.connect() as connection:
        pages = connection.exec_driver_sql("PRAGMA page_count").scalar()

    def disk_full(dbapi_connection, _record):
        dbapi_connection.execute(f"PRAGMA max_page_count = {pages}")

    event.listen(engine, "connect", disk_full)
    engine.dispose()
    try:
        queue_state = wait_for(lambda: (q := client.get("/api/queue").json())["blocked_reason"] and q, timeout_s=30)
        assert f"the end of trial {first} is not stored yet" in queue_state["blocked_reason"]
        assert "disk holding the database is full" in queue_state["blocked_reason"]
        assert client.get(f"/api/trials/{second}").json()["status"] == "queued"
    finally:
        event.remove(engine, "connect", disk_full)
        engine.dispose()
    ended = wait_until_finished(client, [first, second])
    assert ended[0]["status"] == "failed" and ended[0]["exit_reason"].startswith("storage failed: the disk")
    assert ended[1]["status"] == "succeeded"
    assert client.get("/api/queue").json()["blocked_reason"] is None
    data_dir = client.app.state.settings.data_dir
    with sqlite3.connect(data_dir / "burrowlab.db") as db:
        assert db.execute("PRAGMA integrity_check").fetchone() == ("ok",)
        seqs = [r[0] for r in db.execute("SELECT seq FROM samples WHERE trial_id = ? ORDER BY seq", (first,))]
    assert seqs == list(range(len(seqs))) and len(seqs) == ended[0]["n_samples"] >= 5  # nothing measured was lost
