"""The learning loop: each round plans with the current model, executes the plan on the robot, measures the hit
rate and the model's error, retrains on all finished trials (the executions included) and plans again.

A loop is a small state machine kept in its row; ``LoopDriver`` (one thread in the API process) moves every
running loop forward when the job or trials it waits for have finished. Each round is ordinary jobs and trials.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from burrowlab.errors import Conflict, NotFound
from burrowlab.learning import service as models
from burrowlab.learning.config import HeightModelConfig
from burrowlab.learning.models import ModelStatus
from burrowlab.learning.schemas import TrainRequest
from burrowlab.planning import service as plans
from burrowlab.planning.models import LearningLoop, LoopPhase, LoopStatus, PlanStatus
from burrowlab.planning.schemas import PlanCreate
from burrowlab.timeutil import utcnow
from burrowlab.trials import service as trials
from burrowlab.trials.models import FINISHED, Trial

log = logging.getLogger(__name__)

HIT_TOLERANCE_CM = 1.0


class LoopNotFound(NotFound):
    def __init__(self, loop_id: int) -> None:
        super().__init__(f"loop {loop_id} not found")


def start_loop(
    session: Session,
    *,
    target_height_cm: float,
    rounds: int,
    executions_per_round: int,
    steps: int,
    seed: int,
    epochs: int,
    model_id: int | None,
) -> LearningLoop:
    model = plans.model_for(session, model_id, ("body", "model_id"))
    loop = LearningLoop(
        target_height_cm=target_height_cm,
        rounds=rounds,
        executions_per_round=executions_per_round,
        steps=steps,
        seed=seed,
        epochs=epochs,
        model_id=model.id,
        status=LoopStatus.running,
        phase=LoopPhase.plan,
        current_round=1,
        history=[],
    )
    session.add(loop)
    session.flush()
    return loop


def get_loop(session: Session, *, loop_id: int) -> LearningLoop:
    loop = session.get(LearningLoop, loop_id)
    if loop is None:
        raise LoopNotFound(loop_id)
    return loop


def list_loops(session: Session) -> list[LearningLoop]:
    return list(session.scalars(select(LearningLoop).order_by(LearningLoop.id.desc())))


def cancel_loop(session: Session, *, loop_id: int) -> LearningLoop:
    loop = get_loop(session, loop_id=loop_id)
    if loop.status != LoopStatus.running:
        raise Conflict(f"loop {loop_id} has already ended ({loop.status})")
    _end(loop, LoopStatus.cancelled, "cancelled (its running plan, trials or training go on; cancel them apart)")
    return loop


def hit(min_height_cm: float | None, target_cm: float) -> bool:
    """An execution hits when the middle sensor got down to the target, within the tolerance."""
    return min_height_cm is not None and min_height_cm <= target_cm + HIT_TOLERANCE_CM


def _end(loop: LearningLoop, status: LoopStatus, error: str | None = None) -> None:
    loop.status, loop.phase, loop.error, loop.finished_at = status, LoopPhase.done, error, utcnow()


def _record(loop: LearningLoop, **fields) -> None:
    history = [dict(entry) for entry in loop.history]
    if not history or history[-1]["round"] != loop.current_round:
        history.append({"round": loop.current_round})
    history[-1].update(fields)
    loop.history = history


def advance(
    session: Session, loop: LearningLoop, *, submit_job: Callable[[int], None], notify_runner: Callable[[], None]
) -> None:
    """Move one loop forward if what it waits for is done. Submissions happen after the caller commits."""
    entry = loop.history[-1] if loop.history and loop.history[-1]["round"] == loop.current_round else {}
    if loop.phase == LoopPhase.plan:
        request = PlanCreate(
            target_height_cm=loop.target_height_cm,
            steps=loop.steps,
            model_id=loop.model_id,
            seed=loop.seed + loop.current_round,
        )
        (record,) = plans.create_plans(session, requests=[request])
        _record(loop, model_id=loop.model_id, plan_id=record.id, plan_job_id=record.job_id)
        loop.phase = LoopPhase.planning
        submit_job(record.job_id)
    elif loop.phase == LoopPhase.planning:
        record = plans.get_plan(session, plan_id=entry["plan_id"])
        if record.status == PlanStatus.ready:
            seed = loop.seed + 1000 * loop.current_round
            batch = plans.execute(session, plan_id=record.id, count=loop.executions_per_round, seed=seed)
            trial_ids = trials.trial_ids_of(session, batch_id=batch.id)
            _record(loop, trial_ids=trial_ids, predicted_final_cm=(record.predicted_height_cm or [None])[-1])
            loop.phase = LoopPhase.executing
            notify_runner()
        elif record.status != PlanStatus.planning:
            _end(loop, LoopStatus.failed, f"round {loop.current_round}: plan {record.id} {record.status}")
    elif loop.phase == LoopPhase.executing:
        executed = session.scalars(select(Trial).where(Trial.id.in_(entry["trial_ids"]))).all()
        if any(t.status not in FINISHED for t in executed):
            return
        record = plans.get_plan(session, plan_id=entry["plan_id"])
        errors = [e.rmse_cm for e in plans.executions(session, plan=record) if e.rmse_cm is not None]
        finals = [t.final_height_cm for t in executed if t.final_height_cm is not None]
        _record(
            loop,
            hit_rate=float(np.mean([hit(t.min_height_cm, loop.target_height_cm) for t in executed])),
            mean_final_cm=float(np.mean(finals)) if finals else None,
            model_rmse_cm=float(np.mean(errors)) if errors else None,
        )
        current = models.get_model(session, model_id=loop.model_id or 0)
        train = TrainRequest(
            epochs=loop.epochs,
            seed=loop.seed + loop.current_round,
            hyperparameters=HeightModelConfig(**current.hyperparameters),
        )
        retrained = models.start_training(session, request=train, code_version=current.code_version)
        _record(loop, retrained_model_id=retrained.id, train_job_id=retrained.job_id)
        loop.phase = LoopPhase.training
        submit_job(retrained.job_id)
    elif loop.phase == LoopPhase.training:
        retrained = models.get_model(session, model_id=entry["retrained_model_id"])
        if retrained.status == ModelStatus.ready:
            _record(loop, retrained_validation_rmse_cm=retrained.validation_rmse_cm)
            loop.model_id = retrained.id
            if loop.current_round >= loop.rounds:
                _end(loop, LoopStatus.succeeded)
            else:
                loop.current_round += 1
                loop.phase = LoopPhase.plan
        elif retrained.status != ModelStatus.training:
            _end(loop, LoopStatus.failed, f"round {loop.current_round}: training {retrained.status}")


class LoopDriver:
    """Moves every running loop forward, twice a second, in one thread."""

    def __init__(
        self,
        *,
        sessions: sessionmaker,
        submit_job: Callable[[int], None],
        notify_runner: Callable[[], None],
        interval_s: float = 0.5,
    ) -> None:
        self._sessions = sessions
        self._submit_job = submit_job
        self._notify_runner = notify_runner
        self._interval_s = interval_s
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="loop-driver", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(10)

    def notify(self) -> None:
        self._wake.set()

    def tick(self) -> None:
        with self._sessions() as session:
            running = list(session.scalars(select(LearningLoop.id).where(LearningLoop.status == LoopStatus.running)))
        for loop_id in running:
            to_submit: list[int] = []
            notify = False

            def note_notify() -> None:
                nonlocal notify
                notify = True

            try:
                with self._sessions.begin() as session:
                    loop = session.get(LearningLoop, loop_id)
                    if loop is not None and loop.status == LoopStatus.running:
                        advance(session, loop, submit_job=to_submit.append, notify_runner=note_notify)
            except Exception as error:
                log.exception("loop %d could not advance", loop_id)
                with self._sessions.begin() as session:
                    loop = session.get(LearningLoop, loop_id)
                    if loop is not None:
                        _end(loop, LoopStatus.failed, f"{type(error).__name__}: {error}")
                continue
            for job_id in to_submit:  # after the commit: the engine reads the rows
                self._submit_job(job_id)
            if notify:
                self._notify_runner()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self.tick()
            except Exception:
                log.exception("the loop driver's tick failed")
            self._wake.wait(self._interval_s)
            self._wake.clear()
