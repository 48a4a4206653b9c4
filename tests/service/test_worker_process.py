"""The job worker `shocklab serve` hosts: a niced child process, restarted, ended with it."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import httpx
import pytest

from backend.jobs.process import WORKER_NICENESS, WorkerProcess, WorkerProcesses
from backend.jobs.runner import MAX_ABANDONED_ATTEMPTS, release_abandoned
from backend.settings import Settings
from backend.storage.database import Database
from backend.storage.migrations import upgrade
from backend.storage.repositories import JobRepository, WorkshopRepository
from tests.service.conftest import (
    LiveServer,
    Tenant,
    free_port,
    make_tenant,
    random_vin,
    running_server,
    wait_for,
)
from tests.service.recordings import recording_csv

pytestmark = pytest.mark.xdist_group("worker_process")


def _parent_pid(pid: int) -> int:
    # /proc/PID/stat: "pid (comm) state ppid ..."; comm may hold spaces, so split after ")".
    stat = Path(f"/proc/{pid}/stat").read_text()
    return int(stat.rsplit(")", 1)[1].split()[1])


def _ended(pid: int) -> bool:
    """Whether the process is gone or a zombie nobody has reaped yet."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return True
    return stat.rsplit(")", 1)[1].split()[0] in ("Z", "X")


def _children(pid: int) -> list[int]:
    """The child processes of `pid`, whichever of its threads started them."""
    tasks = Path(f"/proc/{pid}/task").iterdir()
    return [int(c) for t in tasks for c in (t / "children").read_text().split()]


def _worker(server: LiveServer) -> WorkerProcess:
    workers = server.app.state.worker
    assert isinstance(workers, WorkerProcesses) and len(workers.members) == 1
    return workers.members[0]


def _friction_done(client: httpx.Client, tenant: Tenant, seed: int) -> None:
    """Upload one recording; its friction job finishes (so a worker took it)."""
    r = client.post(
        "/api/v1/measurements",
        files={"file": ("rl.csv", recording_csv(seed=seed), "text/csv")},
        data={"vin": random_vin()},
        headers=tenant.stand,
    )
    assert r.status_code == 201, r.text
    mid = r.json()["id"]

    def done() -> bool:
        m = client.get(f"/api/v1/measurements/{mid}", headers=tenant.technician).json()
        status = m["result"]["friction"]["status"]
        assert status in ("pending", "running", "done"), m["result"]["friction"]
        return status == "done"

    wait_for(done, timeout=60)


def _worker_niceness() -> int:
    """The worker is WORKER_NICENESS nicer than its server (this process, or a child that
    inherited its niceness): a suite run under `nice` sees the sum, capped at 19."""
    return min(19, os.getpriority(os.PRIO_PROCESS, 0) + WORKER_NICENESS)


def test_jobs_run_in_a_niced_child_process(
    server: LiveServer, client: httpx.Client, tenant: Tenant
) -> None:
    pid = wait_for(lambda: _worker(server).pid)
    assert _parent_pid(pid) == os.getpid()
    # Not in the server's process group: a terminal's Ctrl+C reaches the server only.
    assert os.getpgid(pid) != os.getpgid(os.getpid())
    wait_for(lambda: os.getpriority(os.PRIO_PROCESS, pid) == _worker_niceness())
    _friction_done(client, tenant, seed=21)
    assert _worker(server).pid == pid


def test_a_killed_worker_is_restarted_and_stopped_with_the_server(
    make_settings: Callable[..., Settings],
) -> None:
    with running_server(make_settings()) as server:
        tenant = make_tenant(server)
        first = wait_for(lambda: _worker(server).pid)
        os.kill(first, signal.SIGKILL)
        second = wait_for(lambda: (p := _worker(server).pid) not in (None, first) and p, 30)
        with httpx.Client(base_url=server.url, timeout=30) as client:
            _friction_done(client, tenant, seed=22)
    assert _ended(second)


def test_the_workers_one_per_core_end_when_the_server_is_killed(
    make_settings: Callable[..., Settings],
) -> None:
    settings = make_settings(worker_processes=0)  # the default: one per core
    env = {k: v for k, v in os.environ.items() if not k.startswith("SHOCKLAB_")}
    env |= settings.as_environment()
    port = free_port()
    serve = subprocess.Popen(
        [sys.executable, "-m", "backend.cli", "serve", "--port", str(port)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:

        def healthy() -> bool:
            try:
                return httpx.get(f"http://127.0.0.1:{port}/healthz").status_code == 200
            except httpx.TransportError:
                return False

        wait_for(healthy, timeout=300)  # sized for a loaded machine: the imports take long
        cores = os.cpu_count() or 1
        worker_pids = wait_for(lambda: (c := _children(serve.pid)) and len(c) == cores and c, 30)
        for pid in worker_pids:
            wait_for(lambda pid=pid: os.getpriority(os.PRIO_PROCESS, pid) == _worker_niceness())
    finally:
        serve.kill()  # SIGKILL: the server cannot stop its workers itself
        serve.wait()
    for pid in worker_pids:
        wait_for(lambda pid=pid: _ended(pid), timeout=20)


def test_jobs_a_killed_worker_left_running_are_queued_again_or_failed_after_max_attempts(
    make_settings: Callable[..., Settings],
) -> None:
    settings = make_settings(worker_threads=0)
    database = Database(settings.database_url)
    upgrade(database.engine)
    exited = subprocess.Popen([sys.executable, "-c", "pass"])
    exited.wait()  # reaped: its pid names no process now
    alive = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    host = socket.gethostname()
    workers = {
        "killed": f"{host}:{exited.pid}",
        "exhausted": f"{host}:{exited.pid}",
        "alive": f"{host}:{alive.pid}",
        # A restarted container's worker has its predecessor's pid: gone at its start.
        "own_pid": f"{host}:{os.getpid()}",
        "elsewhere": f"another-host.example:{exited.pid}",
    }
    try:
        with database.session() as s:
            workshop_id = WorkshopRepository(s).create(f"w-{exited.pid}").id
            jobs = JobRepository(s, workshop_id)
            ids = {
                name: jobs.add("complete_analysis", {"measurement_id": 0}).id for name in workers
            }
            for name, worker in workers.items():
                assert jobs.claim(ids[name], worker)
            # Its worker was killed each time it ran it.
            jobs.get(ids["exhausted"]).attempts = MAX_ABANDONED_ATTEMPTS
            s.commit()
        released = release_abandoned(database, starting=True)
        again_after = release_abandoned(database, starting=False)
    finally:
        alive.kill()
        alive.wait()

    def status(name: str) -> tuple[str, str | None]:
        with database.session() as s:
            job = JobRepository(s, workshop_id).get(ids[name])
            return job.status.value, job.error

    assert sorted(job_id for _, job_id, _ in released) == sorted([ids["killed"], ids["own_pid"]])
    assert again_after == []  # released once: one message per abandoned job
    assert status("killed") == ("queued", None)
    assert status("own_pid") == ("queued", None)
    worker = workers["exhausted"]
    assert status("exhausted") == (
        "failed",
        f"the worker process {worker} stopped during this job, attempt "
        f"{MAX_ABANDONED_ATTEMPTS} of {MAX_ABANDONED_ATTEMPTS}; retry it",
    )
    assert status("alive") == ("running", None)
    assert status("elsewhere") == ("running", None)
    database.dispose()
