"""Running one job in a worker: claim it, call its kind, record the result or the error."""

from __future__ import annotations

import json
import logging
import math
import os
import socket
import time
from typing import Any

from backend.jobs.registry import JobContext, kind_function
from backend.storage.database import Database
from backend.storage.models import JOB_MESSAGE_LENGTH
from backend.storage.repositories import JobRepository, release_abandoned_jobs
from models.vehicle import ModelLibrary

log = logging.getLogger(__name__)

# A job's progress is written at most this often (the first report at once).
PROGRESS_MIN_INTERVAL_S = 0.5


def _describe(exc: Exception) -> str:
    text = str(exc)
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _json_result(result: Any) -> dict[str, Any]:
    if not isinstance(result, dict):
        raise TypeError(f"a job must return a dict, got {type(result).__name__}")
    json.dumps(result, allow_nan=False)  # raises here rather than deep inside the database driver
    return result


def worker_id() -> str:
    """This process as the jobs table names a job's worker: "host:pid"."""
    return f"{socket.gethostname()}:{os.getpid()}"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: it exists
        return True
    return True


# A job whose worker died this often is failed rather than queued again: it may be
# what kills its worker (memory), and a retry is then a person's decision.
MAX_ABANDONED_ATTEMPTS = 3


def release_abandoned(database: Database, *, starting: bool) -> list[tuple[int, int, str]]:
    """Queue again the running jobs of this host's worker processes that are gone.

    `starting`: this process has claimed no job yet, so a job naming its own pid is a
    dead predecessor's (a restarted container reuses the pid). Returns (workshop id,
    job id, kind) of the jobs queued again, committed; their messages are the caller's.
    """
    me = os.getpid()

    def gone(pid: int) -> bool:
        return (starting and pid == me) or not _alive(pid)

    with database.session() as session:
        released = release_abandoned_jobs(
            session, socket.gethostname(), gone, MAX_ABANDONED_ATTEMPTS
        )
        session.commit()
    if released:
        log.warning("%d job(s) of a stopped worker process queued again", len(released))
    return released


def run_job(database: Database, models: ModelLibrary, workshop_id: int, job_id: int) -> None:
    """Run a queued job to its end; a message for a job that is not queued is dropped.

    `models` is the job's workshop's vehicle model library.
    """
    with database.session() as session:
        jobs = JobRepository(session, workshop_id)
        if not jobs.claim(job_id, worker_id()):
            log.info("job %s of workshop %s is not queued: message dropped", job_id, workshop_id)
            return
        job = jobs.get(job_id)
        session.commit()

    last_written = -math.inf

    def report(fraction: float, message: str | None) -> None:
        # Every report is a write transaction (on SQLite the one writer lock the uploads
        # also need): a fit reporting each iteration is written once per interval.
        nonlocal last_written
        now = time.monotonic()
        if now - last_written < PROGRESS_MIN_INTERVAL_S:
            return
        last_written = now
        with database.session() as s:
            text = None if message is None else message[:JOB_MESSAGE_LENGTH]
            JobRepository(s, workshop_id).report(job_id, fraction, text)
            s.commit()

    ctx = JobContext(job_id, workshop_id, job.attempts, database.session, models, report)
    try:
        result = _json_result(kind_function(job.kind)(ctx, job.payload))
    except Exception as exc:
        log.exception("job %s (%s) failed", job_id, job.kind)
        with database.session() as s:
            JobRepository(s, workshop_id).fail(job_id, _describe(exc))
            s.commit()
        return
    with database.session() as s:
        JobRepository(s, workshop_id).finish(job_id, result)
        s.commit()
