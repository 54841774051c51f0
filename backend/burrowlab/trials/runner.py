"""The one owner of the robot: runs queued trials one at a time, in order, at each trial's rate.

Samples are committed in small transactions (at most ``flush_interval_s`` of wall time apart), together with the
trial's running summaries, so a crash loses at most the last interval and never leaves a half-written sample.
Queue control follows bluesky-queueserver: pause takes effect after the current trial, resume carries on, abort
ends the current trial now (its samples are kept) and the queue moves on unless paused.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from sqlalchemy.orm import sessionmaker

from burrowlab.calibrations import service as calibrations
from burrowlab.db import storage_fault
from burrowlab.errors import Conflict
from burrowlab.hardware.protocol import Reading, Robot, RobotFault
from burrowlab.robot.gaits import generate_commands, n_samples_for
from burrowlab.robot.safety import UnsafeSequence, check_sequence
from burrowlab.robot.sensing import height_from_field
from burrowlab.trials import service as trials
from burrowlab.trials.columns import CMD_COLUMNS, FIELD_COLUMNS, HEALTH_COLUMNS, HEIGHT_COLUMNS, POS_COLUMNS
from burrowlab.trials.models import TrialStatus

log = logging.getLogger(__name__)

ABORTED_REASON = "aborted by user"
ESTOP_REASON = "aborted: emergency stop"
SHUTDOWN_REASON = "aborted: the server shut down during the trial"
COMPLETED_REASON = "completed"
RETRY_S = 0.5
END_WRITE_ATTEMPTS = 3


class QueueState(StrEnum):
    idle = "idle"
    running = "running"
    paused = "paused"


class EstopLatched(Conflict):
    def __init__(self) -> None:
        super().__init__("the emergency stop is latched: POST /api/robot/estop/clear first")


class NothingRunning(Conflict):
    def __init__(self) -> None:
        super().__init__("no trial is running")


@dataclass(frozen=True)
class TrialPlan:
    """What the runner needs of a trial row, copied out so no ORM object crosses threads."""

    trial_id: int
    strategy: str
    params: dict
    seed: int
    rate_hz: float
    duration_s: float
    calibration_k: float


SampleRow = dict[str, float | int]


def sample_row(*, trial_id: int, seq: int, t_s: float, command: np.ndarray, reading: Reading, k: float) -> SampleRow:
    heights = height_from_field(reading.fields_ut, k)
    row: SampleRow = {"trial_id": trial_id, "seq": seq, "t_s": t_s}
    row.update(zip(CMD_COLUMNS, command.tolist(), strict=True))
    row.update(zip(POS_COLUMNS, reading.positions_deg.tolist(), strict=True))
    row.update(zip(FIELD_COLUMNS, reading.fields_ut.reshape(-1).tolist(), strict=True))
    row.update(zip(HEIGHT_COLUMNS, heights.tolist(), strict=True))
    row.update({name: reading.extras.get(name) for name in HEALTH_COLUMNS})
    return row


class TrialRunner:
    def __init__(
        self,
        *,
        sessions: sessionmaker,
        robot: Robot,
        flush_interval_s: float = 1.0,
        poll_s: float = 0.1,
        publish: Callable[..., object] | None = None,
        max_temperature_c: float = 70.0,
        max_load_pct: float = 90.0,
    ) -> None:
        # Like bluesky's suspenders: servo health over a limit pauses the queue after the current trial.
        self.max_temperature_c, self.max_load_pct = max_temperature_c, max_load_pct
        self.pause_reason: str | None = None
        # A finished trial whose end storage refused: (trial id, unsaved samples, status, reason).
        self.unrecorded_end: tuple[int, list[SampleRow], TrialStatus, str] | None = None
        self.blocked_reason: str | None = None
        self._sessions = sessions
        # Live consumers (the dashboard's bus) hear of every sample and state change; they must never block.
        self._publish = publish or (lambda kind, **payload: None)
        self.robot = robot
        self._flush_interval_s = flush_interval_s
        self._poll_s = poll_s
        self._lock = threading.Lock()
        self._paused = False
        self.estopped = False
        self._current_trial_id: int | None = None
        self._abort = threading.Event()
        self._wake = threading.Event()
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None

    # -- lifecycle -------------------------------------------------------------------------------------------

    def recover(self) -> list[int]:
        """Mark trials cut off by a crash as failed; call once before the first trial runs."""
        with self._sessions.begin() as session:
            interrupted = trials.fail_interrupted_trials(session)
        if interrupted:
            log.warning("marked %d interrupted trial(s) failed: %s", len(interrupted), interrupted)
        return interrupted

    def start(self) -> None:
        self.recover()
        self._thread = threading.Thread(target=self._loop, name="trial-runner", daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 10.0) -> None:
        self._stopping.set()
        self._abort.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
        self.robot.close()

    # -- queue control ---------------------------------------------------------------------------------------

    def state(self) -> tuple[QueueState, int | None]:
        with self._lock:
            if self._paused or self.estopped:
                return QueueState.paused, self._current_trial_id
            if self._current_trial_id is not None:
                return QueueState.running, self._current_trial_id
            return QueueState.idle, None

    def _announce_queue(self) -> None:
        state, current = self.state()
        self._publish("queue", state=str(state), current_trial_id=current, estop=self.estopped)

    def pause(self) -> None:
        with self._lock:
            self._paused = True
        self._announce_queue()

    def estop(self) -> int | None:
        """Latch the e-stop: abort the running trial now, torque off, take no trial until it is cleared."""
        with self._lock:
            self.estopped = True
            current = self._current_trial_id
            self._abort.set()
        if current is None:
            self.robot.emergency_stop()  # idle: nobody else is using the robot
        # else the runner thread stops the robot as soon as the abort wakes it (one owner of the bus)
        self._announce_queue()
        return current

    def clear_estop(self) -> None:
        with self._lock:
            self.estopped = False
        self._wake.set()
        self._announce_queue()

    def resume(self) -> None:
        if self.estopped:
            raise EstopLatched()
        with self._lock:
            self._paused = False
            self.pause_reason = None
        self._wake.set()
        self._announce_queue()

    def notify(self) -> None:
        """New trials were queued: look now rather than at the next poll."""
        self._wake.set()

    def abort(self) -> int:
        with self._lock:
            if self._current_trial_id is None:
                raise NothingRunning()
            self._abort.set()
            return self._current_trial_id

    # -- running ---------------------------------------------------------------------------------------------

    def _loop(self) -> None:
        while not self._stopping.is_set():
            with self._lock:
                paused = self._paused or self.estopped
            try:
                ran = False if paused else self.run_next()
            except Exception:
                # A locked or unavailable database must not kill the only thread that runs trials.
                log.exception("the runner could not take the next trial; retrying in %.1f s", RETRY_S)
                self._stopping.wait(RETRY_S)
                continue
            if not ran:
                self._wake.wait(self._poll_s)
                self._wake.clear()

    def run_pending(self, on_trial_done: Callable[[int], None] | None = None) -> int:
        """Run queued trials in the calling thread until none is left (the headless campaign uses this)."""
        done = 0
        while not self._stopping.is_set() and not self.estopped:
            plan = self._claim()
            if plan is None:
                return done
            self._execute(plan)
            done += 1
            if on_trial_done:
                on_trial_done(plan.trial_id)
        return done

    def run_next(self) -> bool:
        if self.unrecorded_end is not None and not self._record_end(*self.unrecorded_end, attempts=1):
            return False
        plan = self._claim()
        if plan is None:
            return False
        self._execute(plan)
        return True

    def _claim(self) -> TrialPlan | None:
        if self.estopped:
            return None
        with self._sessions.begin() as session:
            calibration = calibrations.active_calibration(session)
            trial = trials.claim_next_trial(session, robot=self.robot.kind, calibration_id=calibration.id)
            if trial is None:
                return None
            plan = TrialPlan(
                trial_id=trial.id,
                strategy=trial.strategy,
                params=dict(trial.params),
                seed=trial.seed,
                rate_hz=trial.rate_hz,
                duration_s=trial.duration_s,
                calibration_k=calibration.k,
            )
        with self._lock:
            self._current_trial_id = plan.trial_id
            self._abort.clear()
        self._publish("trial", trial_id=plan.trial_id, status="running", strategy=plan.strategy, exit_reason=None)
        self._announce_queue()
        return plan

    def _execute(self, plan: TrialPlan) -> None:
        trial_id = plan.trial_id
        status, reason = TrialStatus.succeeded, COMPLETED_REASON
        buffer: list[SampleRow] = []
        try:
            status, reason = self._drive(plan, buffer)
        except RobotFault as fault:
            status, reason = TrialStatus.failed, f"robot fault: {fault}"
        except Exception as error:
            log.exception("trial %d failed", trial_id)
            fault = storage_fault(error)
            if fault is not None:
                status, reason = TrialStatus.failed, f"storage failed: {fault}"
            else:
                status, reason = TrialStatus.failed, f"internal error: {type(error).__name__}: {error}"
        finally:
            try:
                if self.estopped:
                    self.robot.emergency_stop()
                self.robot.end_trial()
            except Exception:
                log.exception("robot did not stop cleanly after trial %d", trial_id)
            self._record_end(trial_id, buffer, status, reason)
            with self._lock:
                self._current_trial_id = None
            self._publish("trial", trial_id=trial_id, status=str(status), strategy=plan.strategy, exit_reason=reason)
            self._announce_queue()

    def _record_end(
        self,
        trial_id: int,
        buffer: list[SampleRow],
        status: TrialStatus,
        reason: str,
        attempts: int = END_WRITE_ATTEMPTS,
    ) -> bool:
        """Store the trial's last samples and its end in one transaction. If storage refuses (a full disk), the
        end is kept in memory and retried before any other trial starts: the queue waits for the disk rather than
        running trials it cannot record, and the trial's samples are saved once there is room."""
        for attempt in range(1, attempts + 1):
            try:
                with self._sessions.begin() as session:
                    trials.append_samples(session, trial_id=trial_id, rows=buffer)
                    trials.finish_trial(session, trial_id=trial_id, status=status, reason=reason)
                self.unrecorded_end, self.blocked_reason = None, None
                return True
            except Exception as error:
                log.warning("could not record the end of trial %d (attempt %d): %s", trial_id, attempt, error)
                problem = storage_fault(error) or f"{type(error).__name__}: {error}"
                if attempt < attempts:
                    time.sleep(RETRY_S * attempt)
        if self.unrecorded_end is None:
            log.error("the end of trial %d is not stored yet; no trial starts until it is", trial_id)
        self.unrecorded_end = (trial_id, buffer, status, reason)
        self.blocked_reason = f"the end of trial {trial_id} is not stored yet ({problem}); no trial starts until it is"
        return False

    def _drive(self, plan: TrialPlan, buffer: list[SampleRow]) -> tuple[TrialStatus, str]:
        n = n_samples_for(plan.duration_s, plan.rate_hz)
        commands = generate_commands(plan.strategy, plan.params, seed=plan.seed, n_samples=n, rate_hz=plan.rate_hz)
        if plan.strategy == "plan":  # planned sequences are checked whole before anything moves
            try:
                check_sequence(commands, plan.rate_hz)
            except UnsafeSequence as unsafe:
                return TrialStatus.failed, f"rejected before it ran: {unsafe}"
        period = 1.0 / plan.rate_hz
        scale = self.robot.time_scale
        self.robot.start_trial(seed=plan.seed, rate_hz=plan.rate_hz)
        started = last_flush = time.monotonic()
        for seq in range(n):
            if self._abort.is_set():
                return self._aborted()
            self.robot.move(commands[seq])
            t_next = (seq + 1) * period
            if scale > 0:
                remaining = started + t_next * scale - time.monotonic()
                if remaining > 0 and self._abort.wait(remaining):
                    return self._aborted()
            self.robot.advance_to(t_next)
            reading = self.robot.read()
            row = sample_row(
                trial_id=plan.trial_id,
                seq=seq,
                t_s=seq * period,
                command=commands[seq],
                reading=reading,
                k=plan.calibration_k,
            )
            buffer.append(row)
            self._check_health(row)
            self._publish(
                "sample",
                trial_id=plan.trial_id,
                sample=seq,
                t_s=row["t_s"],
                n_samples=n,
                cmd_deg=commands[seq].tolist(),
                pos_deg=reading.positions_deg.tolist(),
                heights_cm=[row[c] for c in HEIGHT_COLUMNS],
            )
            if time.monotonic() - last_flush >= self._flush_interval_s:
                with self._sessions.begin() as session:
                    trials.append_samples(session, trial_id=plan.trial_id, rows=buffer)
                buffer.clear()
                last_flush = time.monotonic()
        return TrialStatus.succeeded, COMPLETED_REASON

    def _check_health(self, row: SampleRow) -> None:
        temperature, load = row.get("max_temperature_c"), row.get("max_load_pct")
        reason = None
        if temperature is not None and temperature > self.max_temperature_c:
            reason = f"a servo reached {temperature:g} °C (limit {self.max_temperature_c:g})"
        elif load is not None and load > self.max_load_pct:
            reason = f"a servo reached {load:g} % load (limit {self.max_load_pct:g})"
        if reason and not self._paused:
            log.warning("pausing the queue: %s", reason)
            self.pause_reason = reason
            self.pause()

    def _aborted(self) -> tuple[TrialStatus, str]:
        if self.estopped:
            return TrialStatus.aborted, ESTOP_REASON
        return TrialStatus.aborted, SHUTDOWN_REASON if self._stopping.is_set() else ABORTED_REASON
