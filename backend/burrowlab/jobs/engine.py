"""The job engine: submits job rows to Dask and writes back what Dask reports.

Embedded by default: a ``distributed.LocalCluster`` of worker processes (spawned, one thread each). With a
scheduler address it connects to an existing cluster instead, with no other change. Each engine has its own
instance id, which names its event topic, its task keys and its cancel flags, so two engines on one cluster
(or an engine and the orphans of its predecessor) never hear each other.

Threads: Dask calls back on its own loop thread; those callbacks only put messages in an inbox. One recorder
thread applies them to the database in order, through the jobs service.
"""

from __future__ import annotations

import logging
import queue
import threading
import uuid
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from sqlalchemy.orm import sessionmaker

from burrowlab.jobs import service as jobs
from burrowlab.jobs.context import JobAddress, JobCancelled, WorkerLost, run_job
from burrowlab.jobs.kinds import JobKind
from burrowlab.jobs.models import JOB_FINISHED, Job, JobStatus

log = logging.getLogger(__name__)

MAX_ATTEMPTS_AFTER_WORKER_LOSS = 2  # a transient job is run at most twice when workers die under it


@dataclass
class _Running:
    attempt: int
    future: Any
    key: str


class JobEngine:
    def __init__(
        self,
        *,
        sessions: sessionmaker,
        kinds: Mapping[str, JobKind],
        scheduler_address: str | None = None,
        n_workers: int = 2,
        worker_env: Mapping[str, str] | None = None,
        cancel_grace_s: float = 5.0,
        connect_timeout_s: float = 20.0,
    ) -> None:
        self._sessions = sessions
        self.kinds = dict(kinds)
        self.scheduler_address = scheduler_address
        self._n_workers = n_workers
        self._worker_env = dict(worker_env or {})
        self._cancel_grace_s = cancel_grace_s
        self._connect_timeout_s = connect_timeout_s
        self.instance = f"burrowlab-{uuid.uuid4().hex[:12]}"
        self.topic = f"{self.instance}-events"
        self._cluster: Any = None
        self.client: Any = None
        self._inbox: queue.Queue = queue.Queue()
        self._running: dict[int, _Running] = {}
        self._lock = threading.Lock()
        self._recorder: threading.Thread | None = None
        self._timers: list[threading.Timer] = []

    # -- lifecycle -------------------------------------------------------------------------------------------

    def start(self) -> None:
        """Connect (or start the embedded cluster), then recover what a previous run left behind."""
        import dask
        from distributed import Client, LocalCluster

        # An embedded scheduler never runs a task again when its worker dies (Dask's default is 3 times): the
        # job fails or is retried by its own rule. run_job's claim does the same on any other cluster.
        dask.config.set(
            {"distributed.worker.multiprocessing-method": "spawn", "distributed.scheduler.allowed-failures": 0}
        )
        if self.scheduler_address:
            try:
                self.client = Client(self.scheduler_address, timeout=f"{self._connect_timeout_s}s")
            except OSError as error:
                raise RuntimeError(
                    f"cannot reach the Dask scheduler at {self.scheduler_address} (BURROWLAB_DASK_SCHEDULER): {error}"
                ) from error
        else:
            self._cluster = LocalCluster(
                n_workers=self._n_workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",  # nothing of the embedded cluster listens beyond this machine
                dashboard_address="127.0.0.1:0",
                env=self._worker_env,
                silence_logs=logging.WARNING,
            )
            self.client = Client(self._cluster)
        self.client.subscribe_topic(self.topic, lambda event: self._inbox.put(("event", event[1])))
        self._recorder = threading.Thread(target=self._record_loop, name="job-recorder", daemon=True)
        self._recorder.start()
        self._recover()

    def close(self) -> None:
        """Stop recording and disconnect; safe to call on an engine that never (fully) started."""
        for timer in self._timers:
            timer.cancel()
        self._inbox.put(("stop",))
        if self._recorder is not None:
            self._recorder.join(10)
        if self.client is not None:
            self.client.close()
            self.client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def _recover(self) -> None:
        with self._sessions.begin() as session:
            for job in jobs.interrupted_jobs(session):
                if job.engine_key:
                    self._set_cancel_flag(f"{job.engine_key}-cancel")  # stop an orphan still on the cluster
                jobs.finish(session, job, status=JobStatus.failed, error=jobs.INTERRUPTED_REASON)
                if job.params.get("resubmit_on_restart"):
                    jobs.requeue(session, job)
                self._kind(job).on_failure(session, job, job.status)
            queued = [job.id for job in jobs.queued_jobs(session)]
        for job_id in queued:
            self.submit(job_id)

    # -- submitting and cancelling ---------------------------------------------------------------------------

    def _kind(self, job: Job) -> JobKind:
        return self.kinds[job.kind]

    def submit(self, job_id: int) -> None:
        """Send a queued job to the cluster; never a second time while it is running."""
        with self._lock:
            if job_id in self._running:
                return
            try:
                with self._sessions.begin() as session:
                    job = jobs.get_job(session, job_id=job_id)
                    if job.status != JobStatus.queued:
                        return
                    key = f"{self.instance}-job-{job.id}-{job.attempts + 1}"
                    jobs.mark_submitted(session, job, engine_key=key)
                    kind = self._kind(job)
                    payload = kind.prepare(session, job)
                    address = JobAddress(job.id, job.attempts, self.topic, f"{key}-cancel", f"{key}-started")
            except Exception as error:
                log.exception("job %d could not be prepared", job_id)
                self._fail(job_id, f"could not start: {type(error).__name__}: {error}")
                return
            future = self.client.submit(run_job, address, kind.task, payload, key=key, pure=False, retries=0)
            self._running[job_id] = _Running(address.attempt, future, key)
        future.add_done_callback(lambda f: self._inbox.put(("done", job_id, address.attempt, f)))

    def cancel(self, job_id: int, *, started: bool) -> None:
        """Ask a job to stop (its task sees the flag within a second), then force it after the grace period.

        A job that has not started is simply dropped from the cluster.
        """
        with self._lock:
            running = self._running.get(job_id)
        if running is None:
            return
        self._set_cancel_flag(f"{running.key}-cancel")
        if not started:
            self.client.cancel([running.future])
            return
        timer = threading.Timer(self._cancel_grace_s, self._force_cancel, (job_id, running.attempt))
        timer.daemon = True
        self._timers = [t for t in self._timers if t.is_alive()] + [timer]
        timer.start()

    def _set_cancel_flag(self, name: str) -> None:
        from distributed import Event

        try:
            Event(name, client=self.client).set()
        except Exception:
            log.exception("could not raise the cancel flag %s", name)

    def _forget_flags(self, key: str) -> None:
        """The attempt is over: drop its claim and cancel flag from the scheduler (clearing an Event deletes it)."""
        from distributed import Event

        for name in (f"{key}-started", f"{key}-cancel"):
            try:
                Event(name, client=self.client).clear()
            except Exception:
                log.debug("could not clear %s", name, exc_info=True)

    def _force_cancel(self, job_id: int, attempt: int) -> None:
        with self._lock:
            running = self._running.get(job_id)
        if running is None or running.attempt != attempt or running.future.done():
            return
        try:
            workers = [w for w, keys in self.client.processing().items() if running.key in keys]
            log.warning("job %d ignored its cancel flag; cancelling by force on %s", job_id, workers or "no worker")
            self.client.cancel([running.future], force=True)
            if workers:  # its thread cannot be stopped from outside: restart the worker so it is usable again
                self.client.restart_workers(workers)
        except Exception:
            log.exception("forced cancel of job %d did not complete", job_id)

    # -- recording -------------------------------------------------------------------------------------------

    def _record_loop(self) -> None:
        while True:
            message = self._inbox.get()
            if message[0] == "stop":
                return
            try:
                if message[0] == "event":
                    self._on_event(message[1])
                else:
                    self._on_done(*message[1:])
            except Exception:
                log.exception("could not record job message %r", message[:2])

    def _on_event(self, event: dict[str, Any]) -> None:
        with self._sessions.begin() as session:
            job = session.get(Job, event.get("job_id"))
            if job is None or job.attempts != event.get("attempt") or job.status in JOB_FINISHED:
                return
            if event["type"] == "started":
                jobs.mark_running(session, job)
            elif event["type"] == "progress":
                jobs.record_progress(
                    session, job, progress=event["progress"], step=event.get("step"), metrics=event["metrics"]
                )

    def _on_done(self, job_id: int, attempt: int, future: Any) -> None:
        with self._lock:
            running = self._running.get(job_id)
            if running is not None and running.attempt == attempt:
                del self._running[job_id]
        if running is not None and running.attempt == attempt:
            self._forget_flags(running.key)
        result: Any = None
        error_text: str | None = None
        try:
            if future.status == "finished":
                result_status, result = JobStatus.succeeded, future.result()
            elif future.status == "error":
                error = future.exception()
                if isinstance(error, JobCancelled):
                    result_status, error_text = JobStatus.cancelled, "cancelled"
                elif _is_worker_loss(error):
                    self._on_worker_lost(job_id, attempt, f"the worker running it died ({type(error).__name__})")
                    return
                else:
                    result_status, error_text = JobStatus.failed, f"{type(error).__name__}: {error}"
            else:
                result_status, error_text = JobStatus.cancelled, "cancelled by force"
        except Exception as error:  # e.g. a result that cannot be fetched from a dead worker
            result_status, error_text = JobStatus.failed, f"{type(error).__name__}: {error}"
        try:
            self._finish(job_id, attempt, result_status, result, error_text)
        except Exception as error:
            # Storing the result failed (a full disk, say): nothing of it was committed; the job fails.
            log.exception("job %d: storing its result failed", job_id)
            self._fail(job_id, f"storing the result failed: {type(error).__name__}: {error}")

    def _on_worker_lost(self, job_id: int, attempt: int, error_text: str) -> None:
        with self._sessions.begin() as session:
            job = session.get(Job, job_id)
            if job is None or job.attempts != attempt or job.status in JOB_FINISHED:
                return
            kind = self._kind(job)
            retry = kind.retry_on_worker_loss and not job.cancel_requested
            retry = retry and job.attempts < MAX_ATTEMPTS_AFTER_WORKER_LOSS
            if retry:
                log.warning("job %d: %s; running it again (attempt %d)", job_id, error_text, job.attempts + 1)
                jobs.requeue(session, job, why=f"{error_text}; running it again")
            else:
                log.warning("job %d: %s; it fails", job_id, error_text)
                jobs.finish(session, job, status=JobStatus.failed, error=error_text)
                kind.on_failure(session, job, JobStatus.failed)
        if retry:
            self.submit(job_id)

    def _finish(self, job_id: int, attempt: int, status: JobStatus, result: Any, error_text: str | None) -> None:
        # No savepoints here: in SQLite's WAL mode a transaction that reads before it writes cannot wait for the
        # write lock, and a SAVEPOINT would open one before the first read.
        with self._sessions.begin() as session:
            job = session.get(Job, job_id)
            if job is None or job.attempts != attempt or job.status in JOB_FINISHED:
                return
            if status == JobStatus.cancelled and not job.cancel_requested:
                status, error_text = JobStatus.failed, "the cluster dropped the task"
            if status == JobStatus.succeeded and job.cancel_requested:
                status, error_text = JobStatus.cancelled, "cancelled (the task had already finished)"
            if status == JobStatus.succeeded:
                self._kind(job).on_success(session, job, result)
            jobs.finish(session, job, status=status, error=error_text)
            if status != JobStatus.succeeded:
                self._kind(job).on_failure(session, job, status)

    def _fail(self, job_id: int, error: str) -> None:
        with self._sessions.begin() as session:
            job = session.get(Job, job_id)
            if job is not None and jobs.finish(session, job, status=JobStatus.failed, error=error):
                self._kind(job).on_failure(session, job, JobStatus.failed)


def _is_worker_loss(error: BaseException | None) -> bool:
    from distributed.scheduler import KilledWorker

    return isinstance(error, KilledWorker | WorkerLost)
