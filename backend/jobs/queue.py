"""The huey queue behind the jobs table: SqliteHuey in the data dir, or PostgresHuey.

The jobs table is what the API shows; a queue message carries only (workshop id, job id).
Messages are sent when the session that created the job commits, so a worker never takes
a job it cannot see yet.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import timedelta
from functools import cached_property
from typing import Any

from huey import Huey, PostgresHuey, SqliteHuey
from huey.api import TaskWrapper
from huey.consumer import Consumer
from sqlalchemy import event, text
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session

from backend.jobs.registry import import_kind_modules, kind_function, kind_priority
from backend.jobs.runner import release_abandoned, run_job
from backend.niceness import lower_this_thread
from backend.settings import QUEUE_FILE, Settings
from backend.storage.database import Database, private_sqlite_file
from backend.storage.migrations import QUEUE_TABLE_PREFIX
from backend.storage.models import Job
from backend.storage.repositories import JobRepository, queued_jobs_before
from backend.storage.types import utcnow
from models import kernel

log = logging.getLogger(__name__)

QUEUE_NAME = "shocklab"
TASK_NAME = "shocklab.run_job"
_QUEUE_KEY = "shocklab.job_queue"
_PENDING_KEY = "shocklab.pending_jobs"
# Seconds to let running jobs finish when the server stops.
SHUTDOWN_TIMEOUT_S = 30.0
JOB_KERNEL_THREADS = 1  # compiled-kernel threads of a running job
# A process killed between a job's commit and its message leaves it queued with none: a
# worker sends the message again for jobs queued this long that the queue does not hold
# (a duplicate is harmless: the claim drops it), when it starts and then periodically.
LOST_MESSAGE_AFTER = timedelta(minutes=1)
RESEND_INTERVAL_S = 60.0
# How often a worker looks for jobs of this host's dead worker processes (kill -9, OOM)
# and queues them again: one indexed query, so often enough that a sibling worker picks
# them up within seconds.
ABANDONED_CHECK_S = 5.0

# The advisory lock that serialises the creation of the queue's tables on PostgreSQL.
_SCHEMA_LOCK_KEY = 0x5348_4F43  # "SHOC"


@contextmanager
def _queue_schema_lock(database: Database) -> Iterator[None]:
    """Hold a PostgreSQL advisory lock while huey creates its tables.

    Two processes (a server and its worker, two replicas) creating them at the same moment
    collide inside PostgreSQL's CREATE TABLE IF NOT EXISTS (a unique violation in pg_type).
    """
    with database.engine.connect() as conn:
        conn.execute(text("SELECT pg_advisory_lock(:key)"), {"key": _SCHEMA_LOCK_KEY})
        try:
            yield
        finally:
            conn.execute(text("SELECT pg_advisory_unlock(:key)"), {"key": _SCHEMA_LOCK_KEY})
            conn.commit()


# Polling of the SQLite queue when idle, seconds (PostgreSQL is woken by LISTEN/NOTIFY).
_CONSUMER_OPTIONS: dict[str, Any] = {
    "worker_type": "thread",
    "periodic": False,
    "initial_delay": 0.05,
    "backoff": 1.5,
    "max_delay": 1.0,
    "shutdown_timeout": SHUTDOWN_TIMEOUT_S,
}


def _libpq_dsn(url: str) -> str:
    # huey talks to psycopg directly, which wants a libpq URI without SQLAlchemy's driver.
    return make_url(url).set(drivername="postgresql").render_as_string(hide_password=False)


# Niceness of job threads: inside `shocklab serve` a friction fit (a third of a second of
# CPU) must not slow the upload answers that run beside it.
JOB_THREAD_NICENESS = 10


def _yield_to_requests() -> None:
    """Lower this worker thread's scheduling priority (Linux: per thread), once."""
    if getattr(_thread_state, "niced", False):
        return
    _thread_state.niced = True
    lower_this_thread(JOB_THREAD_NICENESS)


_thread_state = threading.local()


class JobQueue:
    """The queue of one database; attaches itself to the database's sessions."""

    def __init__(self, settings: Settings, database: Database) -> None:
        self.settings = settings
        self.database = database
        database.sessions.configure(info={_QUEUE_KEY: self})
        event.listen(database.sessions, "after_commit", self._send_pending)
        event.listen(database.sessions, "after_rollback", self._drop_pending)

    @cached_property
    def _task(self) -> TaskWrapper:
        # Made at first use: constructing the storage opens the queue (and creates its tables).
        huey: Huey
        if self.settings.is_sqlite:
            path = private_sqlite_file(self.settings.ensure_data_dir() / QUEUE_FILE)
            huey = SqliteHuey(QUEUE_NAME, filename=str(path), fsync=True, results=False)
        else:
            with _queue_schema_lock(self.database):
                huey = PostgresHuey(
                    QUEUE_NAME,
                    dsn=_libpq_dsn(self.database.url),
                    table_prefix=QUEUE_TABLE_PREFIX,
                    results=False,
                )
        return huey.task(name=TASK_NAME)(self._execute)

    @property
    def huey(self) -> Huey:
        """The huey instance."""
        return self._task.huey

    def _execute(self, workshop_id: int, job_id: int) -> None:
        _yield_to_requests()
        # Jobs are the unit of parallelism (worker threads, processes, machines): a job's
        # kernels on one thread use a core fully, where several jobs' kernel threads
        # would compete for the same cores (2 cores: 9.3 completed/s against 7.8/s).
        kernel.use_threads(JOB_KERNEL_THREADS)
        run_job(self.database, self.settings.model_library(workshop_id), workshop_id, job_id)

    def send_after_commit(self, session: Session, job: Job) -> None:
        """Queue the job's message once the session commits (dropped if it rolls back)."""
        session.info.setdefault(_PENDING_KEY, []).append((job.workshop_id, job.id, job.kind))

    def _send(self, workshop_id: int, job_id: int, kind: str) -> None:
        # By the kind's priority: a fresh upload's friction result, which a technician
        # waits for, is not queued behind another workshop's re-analyses.
        self._task(workshop_id, job_id, priority=kind_priority(kind))

    def _send_pending(self, session: Session) -> None:
        for workshop_id, job_id, kind in session.info.pop(_PENDING_KEY, ()):
            try:
                self._send(workshop_id, job_id, kind)
            except Exception:
                # The job is committed: failing the request now would answer 500 for what
                # is stored. Its message is sent again by a worker's sweep (resend_lost).
                log.exception("job %d: its queue message was not sent; a worker resends it", job_id)

    def _drop_pending(self, session: Session) -> None:
        session.info.pop(_PENDING_KEY, None)

    def resend_lost(self) -> int:
        """Send again the messages of jobs queued for a while that the queue lacks; how many."""
        waiting = {tuple(task.args) for task in self.huey.pending()}
        with self.database.session() as session:
            queued = queued_jobs_before(session, utcnow() - LOST_MESSAGE_AFTER)
        lost = [job for job in queued if job[:2] not in waiting]
        for workshop_id, job_id, kind in lost:
            self._send(workshop_id, job_id, kind)
        if lost:
            log.warning("%d queued job(s) without a message sent again", len(lost))
        return len(lost)

    def release_abandoned(self, *, starting: bool = False) -> int:
        """Queue again the jobs this host's dead worker processes left running; how many."""
        released = release_abandoned(self.database, starting=starting)
        for workshop_id, job_id, kind in released:
            self._send(workshop_id, job_id, kind)
        return len(released)

    def start_sweeping(self) -> threading.Event:
        """Release abandoned jobs now and every ABANDONED_CHECK_S, resend lost messages
        every RESEND_INTERVAL_S; set the event to stop."""
        stop = threading.Event()
        self.release_abandoned(starting=True)

        def sweep() -> None:
            next_resend = 0.0
            while True:
                try:
                    self.release_abandoned()
                    if time.monotonic() >= next_resend:
                        self.resend_lost()
                        next_resend = time.monotonic() + RESEND_INTERVAL_S
                except Exception:  # the next sweep tries again; the worker goes on
                    log.exception("the job queue's sweep failed")
                if stop.wait(ABANDONED_CHECK_S):
                    return

        threading.Thread(target=sweep, name="job-sweep", daemon=True).start()
        return stop

    def consumer(self, threads: int) -> Consumer:
        """A consumer for `shocklab worker`, which owns its process and signals."""
        import_kind_modules()
        self.start_sweeping()  # a daemon thread: it ends with the worker's process
        # TERM stops gracefully: what service managers send before they kill.
        return self.huey.create_consumer(
            workers=threads, graceful_signal="TERM", **_CONSUMER_OPTIONS
        )

    def close(self) -> None:
        """Close the queue's connections."""
        if "_task" in self.__dict__:
            self.huey.storage.close()


class _HostedConsumer(Consumer):
    """A huey consumer inside the web server's process."""

    def _set_signal_handlers(self) -> None:
        """Keep the host's handlers: uvicorn owns the signals and stops us from its lifespan."""


class BackgroundWorker:
    """Job worker threads inside `shocklab serve`, started and stopped with the app."""

    def __init__(self, queue: JobQueue, threads: int) -> None:
        import_kind_modules()
        self._queue = queue
        self._sweeping: threading.Event | None = None
        self._consumer = _HostedConsumer(queue.huey, workers=threads, **_CONSUMER_OPTIONS)
        self._thread = threading.Thread(target=self._consumer.run, name="job-consumer", daemon=True)

    def start(self) -> None:
        """Start taking jobs (after queueing again those a stopped worker process left running)."""
        self._sweeping = self._queue.start_sweeping()
        self._thread.start()

    def stop(self) -> None:
        """Stop taking jobs, letting running ones finish (up to SHUTDOWN_TIMEOUT_S)."""
        if self._sweeping is not None:
            self._sweeping.set()
        self._consumer.stop(graceful=True)
        self._thread.join(SHUTDOWN_TIMEOUT_S)


def _queue_of(session: Session) -> JobQueue:
    queue = session.info.get(_QUEUE_KEY)
    if not isinstance(queue, JobQueue):
        raise RuntimeError("this session's database has no job queue attached")
    return queue


def enqueue(
    session: Session,
    workshop_id: int,
    kind: str,
    payload: dict[str, Any],
    *,
    stand_id: int | None = None,
) -> Job:
    """Create a queued job of a registered kind; the worker gets it when the session commits."""
    kind_function(kind)  # an unknown kind fails here, not later in the worker
    queue = _queue_of(session)
    job = JobRepository(session, workshop_id).add(kind, payload, stand_id)
    queue.send_after_commit(session, job)
    return job


def retry(jobs: JobRepository, job_id: int) -> Job:
    """Queue a failed job (one `jobs` can see) again, or resend the message of one queued
    for a while; sent when its session commits."""
    queue = _queue_of(jobs.session)
    job = jobs.requeue(job_id, stale_before=utcnow() - LOST_MESSAGE_AFTER)
    queue.send_after_commit(jobs.session, job)
    return job
