"""Jobs through the real huey queue and the consumer inside the live server."""

from __future__ import annotations

import secrets
import threading
from collections.abc import Callable
from datetime import timedelta
from typing import Any

import httpx
import pytest

from backend.jobs import JobContext, enqueue, job_kind
from backend.jobs import queue as queue_module
from backend.jobs.queue import BackgroundWorker, JobQueue
from backend.jobs.registry import UnknownJobKindError
from backend.settings import Settings
from backend.storage.database import Database
from backend.storage.migrations import upgrade
from backend.storage.repositories import JobRepository, WorkshopRepository
from backend.storage.types import utcnow
from tests.service.conftest import LiveServer, Tenant, make_tenant, running_server, wait_for

pytestmark = pytest.mark.xdist_group("jobs")

# Gates the test opens to let a waiting job go on, by name.
_gates: dict[str, threading.Event] = {}


@job_kind("test.gated")
def gated(ctx: JobContext, payload: dict[str, Any]) -> dict[str, Any]:
    """Report half-way, wait for the test to open the gate, finish."""
    ctx.progress(0.5, "half-way")
    if not _gates[payload["gate"]].wait(20):
        raise TimeoutError("the gate was never opened")
    ctx.progress(0.9, "nearly done")
    return {"echo": payload["value"], "attempt": ctx.attempt}


@job_kind("test.fails_first")
def fails_first(ctx: JobContext, payload: dict[str, Any]) -> dict[str, Any]:
    """Fail on the first attempt, succeed on the next."""
    ctx.progress(0.25, "calibrating")
    if ctx.attempt == 1:
        raise RuntimeError("sensor cable unplugged")
    return {"attempt": ctx.attempt}


@job_kind("test.echo")
def echo(ctx: JobContext, payload: dict[str, Any]) -> dict[str, Any]:
    """Give the payload back."""
    return dict(payload)


@pytest.fixture(scope="module")
def settings_overrides() -> dict[str, Any]:
    """Two worker threads in this process (its test job kinds), so a waiting job does not
    hold up the others."""
    return {"worker_threads": 2, "worker_process": False}


def _enqueue(server: LiveServer, tenant: Tenant, kind: str, payload: dict[str, Any]) -> int:
    with server.database.session() as session:
        job = enqueue(session, tenant.workshop_id, kind, payload)
        session.commit()
        return job.id


def _job(client: httpx.Client, tenant: Tenant, job_id: int) -> dict[str, Any]:
    r = client.get(f"/api/v1/jobs/{job_id}", headers=tenant.technician)
    assert r.status_code == 200, r.text
    body: dict[str, Any] = r.json()
    return body


def test_progress_then_result(client: httpx.Client, server: LiveServer, tenant: Tenant) -> None:
    gate = secrets.token_hex(4)
    _gates[gate] = threading.Event()
    job_id = _enqueue(server, tenant, "test.gated", {"gate": gate, "value": 42})

    running = wait_for(lambda: (j := _job(client, tenant, job_id))["progress"] == 0.5 and j)
    assert running["status"] == "running" and running["message"] == "half-way"
    assert running["started_at"] is not None and running["finished_at"] is None
    _gates[gate].set()

    done = wait_for(lambda: (j := _job(client, tenant, job_id))["status"] == "done" and j)
    assert done["result"] == {"echo": 42, "attempt": 1}
    assert done["progress"] == 1.0 and done["attempts"] == 1 and done["error"] is None
    assert done["finished_at"] >= done["started_at"] >= done["created_at"]


def test_failure_is_visible_and_retry_succeeds(
    client: httpx.Client, server: LiveServer, tenant: Tenant
) -> None:
    job_id = _enqueue(server, tenant, "test.fails_first", {})
    failed = wait_for(lambda: (j := _job(client, tenant, job_id))["status"] == "failed" and j)
    assert failed["error"] == "RuntimeError: sensor cable unplugged"
    assert failed["attempts"] == 1 and failed["result"] is None

    r = client.post(f"/api/v1/jobs/{job_id}/retry", headers=tenant.technician)
    assert r.status_code == 202
    assert r.json()["status"] == "queued" and r.json()["error"] is None

    done = wait_for(lambda: (j := _job(client, tenant, job_id))["status"] == "done" and j)
    assert done["result"] == {"attempt": 2} and done["attempts"] == 2

    r = client.post(f"/api/v1/jobs/{job_id}/retry", headers=tenant.technician)
    assert r.status_code == 409
    assert r.json()["error"]["code"] == "job_not_failed"


def test_stand_keys_cannot_retry(client: httpx.Client, server: LiveServer, tenant: Tenant) -> None:
    job_id = _enqueue(server, tenant, "test.fails_first", {})
    r = client.post(f"/api/v1/jobs/{job_id}/retry", headers=tenant.stand)
    assert r.status_code == 403


def _queue_without_consumer(
    make_settings: Callable[..., Settings], workshop: str
) -> tuple[Database, JobQueue, int]:
    """A migrated database with one workshop and its queue, which nothing consumes."""
    settings = make_settings(worker_threads=0)
    database = Database(settings.database_url)
    upgrade(database.engine)
    queue = JobQueue(settings, database)
    with database.session() as session:
        workshop_id = WorkshopRepository(session).create(workshop).id
        session.commit()
    return database, queue, workshop_id


def test_messages_are_sent_on_commit_only(make_settings: Callable[..., Settings]) -> None:
    # No consumer here, so the queue's length is exact.
    database, queue, workshop_id = _queue_without_consumer(make_settings, "queue-test")
    with database.session() as session, pytest.raises(UnknownJobKindError):
        enqueue(session, workshop_id, "test.no_such_kind", {})
    with database.session() as session:
        enqueue(session, workshop_id, "test.fails_first", {})
        assert queue.huey.pending_count() == 0  # not before the commit
        session.rollback()
    assert queue.huey.pending_count() == 0
    with database.session() as session:
        enqueue(session, workshop_id, "test.fails_first", {})
        session.commit()
    assert queue.huey.pending_count() == 1
    queue.close()
    database.dispose()


def _lost_job(database: Database, workshop_id: int, age: timedelta) -> int:
    """A job queued `age` ago whose message never reached the queue (a kill in between)."""
    with database.session() as session:
        job = JobRepository(session, workshop_id).add("test.echo", {"lost": True})
        job.created_at = utcnow() - age
        session.commit()
        return job.id


def _status(database: Database, workshop_id: int, job_id: int) -> str:
    with database.session() as session:
        return JobRepository(session, workshop_id).get(job_id).status.value


def test_lost_messages_are_sent_again_when_a_worker_starts_and_periodically(
    make_settings: Callable[..., Settings], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(queue_module, "RESEND_INTERVAL_S", 0.2)
    database, queue, workshop_id = _queue_without_consumer(make_settings, "resend-test")
    before_start = _lost_job(database, workshop_id, timedelta(minutes=5))
    recent = _lost_job(database, workshop_id, timedelta(0))
    # Nothing waits in the queue: only a resent message can run these jobs.
    assert queue.huey.pending_count() == 0
    worker = BackgroundWorker(queue, 1)
    worker.start()
    try:
        wait_for(lambda: _status(database, workshop_id, before_start) == "done", timeout=120)
        after_start = _lost_job(database, workshop_id, timedelta(minutes=5))
        wait_for(lambda: _status(database, workshop_id, after_start) == "done", timeout=120)
        # Its message may still be in flight: a job queued just now is left alone.
        assert _status(database, workshop_id, recent) == "queued"
    finally:
        worker.stop()
    # A message already waiting in the queue is not sent twice.
    waiting = _lost_job(database, workshop_id, timedelta(minutes=5))
    assert queue.resend_lost() == 1
    assert queue.resend_lost() == 0
    assert queue.huey.pending_count() == 1
    assert _status(database, workshop_id, waiting) == "queued"
    queue.close()
    database.dispose()


def test_a_job_queued_for_a_while_can_be_retried(make_settings: Callable[..., Settings]) -> None:
    with running_server(make_settings(worker_threads=0)) as live:
        tenant = make_tenant(live)
        stale = _lost_job(live.database, tenant.workshop_id, timedelta(minutes=5))
        recent = _lost_job(live.database, tenant.workshop_id, timedelta(0))
        with httpx.Client(base_url=live.url, timeout=60) as http:
            r = http.post(f"/api/v1/jobs/{stale}/retry", headers=tenant.technician)
            assert r.status_code == 202, r.text
            assert r.json()["status"] == "queued"
            assert live.app.state.jobs.huey.pending_count() == 1  # its message, sent again
            r = http.post(f"/api/v1/jobs/{recent}/retry", headers=tenant.technician)
            assert r.status_code == 409
            assert r.json()["error"]["code"] == "job_not_failed"


def test_processes_starting_at_once_create_the_queue_tables_without_a_collision(
    make_settings: Callable[..., Settings],
) -> None:
    # A server and its worker (or two replicas) open the queue at the same moment; on
    # PostgreSQL their CREATE TABLE IF NOT EXISTS collided (a unique violation in pg_type)
    # and the upload whose commit opened the queue answered 500.
    settings = make_settings(worker_threads=0)
    database = Database(settings.database_url)
    upgrade(database.engine)
    queues = [JobQueue(settings, database) for _ in range(6)]
    start, failures = threading.Barrier(len(queues)), []

    def open_queue(queue: JobQueue) -> None:
        start.wait()
        try:
            queue.huey.pending_count()
        except Exception as exc:
            failures.append(exc)

    threads = [threading.Thread(target=open_queue, args=(q,)) for q in queues]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not failures
    for q in queues:
        q.close()
    database.dispose()


def test_a_message_that_fails_to_send_after_the_commit_is_sent_again_by_the_sweep(
    make_settings: Callable[..., Settings], monkeypatch: pytest.MonkeyPatch
) -> None:
    database, queue, workshop_id = _queue_without_consumer(make_settings, "lost-send")
    queue.huey.pending_count()  # the queue exists; only the send fails

    def broken(*args: Any, **kwargs: Any) -> None:
        raise ConnectionError("the queue is unreachable")

    with monkeypatch.context() as m:
        m.setattr(queue, "_send", broken)
        with database.session() as session:
            job_id = enqueue(session, workshop_id, "test.fails_first", {}).id
            session.commit()  # does not raise: the job is stored
    assert queue.huey.pending_count() == 0
    with database.session() as session:
        assert JobRepository(session, workshop_id).get(job_id).status.value == "queued"
    monkeypatch.setattr(queue_module, "LOST_MESSAGE_AFTER", timedelta(0))
    assert queue.resend_lost() == 1
    assert queue.huey.pending_count() == 1
    queue.close()
    database.dispose()


@job_kind("test.chatty")
def chatty(ctx: JobContext, payload: dict[str, Any]) -> dict[str, Any]:
    """Report progress as often as an optimiser does, and the kernel threads it runs with."""
    import numba

    for i in range(payload["reports"]):
        ctx.progress(i / payload["reports"], f"iteration {i}")
    return {"kernel_threads": numba.get_num_threads()}


def test_frequent_progress_is_written_once_per_interval_and_a_job_runs_on_one_kernel_thread(
    make_settings: Callable[..., Settings],
) -> None:
    from sqlalchemy import event

    database, queue, workshop_id = _queue_without_consumer(make_settings, "chatty")
    with database.session() as session:
        job_id = enqueue(session, workshop_id, "test.chatty", {"reports": 200}).id
        session.commit()
    updates: list[str] = []

    def count(conn: Any, cursor: Any, statement: str, *args: Any) -> None:
        if statement.lstrip().upper().startswith("UPDATE JOBS"):
            updates.append(statement)

    event.listen(database.engine, "before_cursor_execute", count)
    # Through the queue's own entry point, as a consumer thread runs it.
    queue._execute(workshop_id, job_id)
    event.remove(database.engine, "before_cursor_execute", count)
    with database.session() as session:
        job = JobRepository(session, workshop_id).get(job_id)
        assert job.status.value == "done" and job.progress == 1.0
        assert job.result == {"kernel_threads": queue_module.JOB_KERNEL_THREADS}
    # The claim, one progress write (the 200 reports took far less than the interval),
    # the finish.
    assert len(updates) <= 4, updates
    queue.close()
    database.dispose()
