"""Fixtures of the service tests: both database backends, a live uvicorn, two workshops.

Every module runs once on SQLite and once on PostgreSQL, each time on a fresh database.
PostgreSQL is the machine's server (SHOCKLAB_TEST_PG_ADMIN, default postgres@127.0.0.1:5432)
or, when none answers, a throwaway cluster made with initdb for the test session.
"""

from __future__ import annotations

import glob
import os
import secrets
import shutil
import socket
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from datetime import timedelta
from pathlib import Path
from typing import Any

import httpx
import psycopg
import pytest
import uvicorn
from fastapi import FastAPI
from psycopg import sql

from backend.api.app import create_app
from backend.api.tokens import issue_token
from backend.settings import Settings
from backend.storage.database import Database
from backend.storage.models import Role
from backend.storage.repositories import StandKeyRepository, UserRepository, WorkshopRepository
from tests.live_service import free_port

BACKENDS = ("sqlite", "postgresql")
PG_ADMIN_ENV = "SHOCKLAB_TEST_PG_ADMIN"
PG_ADMIN_DEFAULT = "postgresql://postgres@127.0.0.1:5432/postgres"
PASSWORD = "correct horse battery"


def _answers(conninfo: str) -> bool:
    try:
        with psycopg.connect(conninfo, connect_timeout=3):
            return True
    except psycopg.OperationalError:
        return False


@contextmanager
def throwaway_cluster() -> Iterator[str]:
    """A PostgreSQL cluster of our own (trust auth) on a free port, removed afterwards."""
    bindirs = sorted(glob.glob("/usr/lib/postgresql/*/bin"))
    initdb = Path(bindirs[-1]) / "initdb" if bindirs else Path(shutil.which("initdb") or "initdb")
    pg_ctl = initdb.with_name("pg_ctl")
    base = Path(tempfile.mkdtemp(prefix="shocklab-pg-"))
    as_user: list[str] = []
    if os.geteuid() == 0:
        # initdb refuses to run as root: run the cluster as the postgres user.
        if subprocess.run(["id", "postgres"], capture_output=True).returncode != 0:
            subprocess.run(["useradd", "--system", "--no-create-home", "postgres"], check=True)
        shutil.chown(base, "postgres")
        as_user = ["runuser", "-u", "postgres", "--"]
    data, port = base / "data", free_port()
    subprocess.run(
        [*as_user, str(initdb), "-A", "trust", "-U", "postgres", "-D", str(data), "--no-sync"],
        check=True,
        capture_output=True,
    )
    options = f"-p {port} -k {base} -c listen_addresses=127.0.0.1 -c fsync=off"
    subprocess.run(
        [
            *as_user,
            str(pg_ctl),
            "-D",
            str(data),
            "-o",
            options,
            "-l",
            str(base / "log"),
            "-w",
            "start",
        ],
        check=True,
        capture_output=True,
    )
    try:
        yield f"postgresql://postgres@127.0.0.1:{port}/postgres"
    finally:
        subprocess.run(
            [*as_user, str(pg_ctl), "-D", str(data), "-m", "immediate", "-w", "stop"],
            capture_output=True,
        )
        shutil.rmtree(base, ignore_errors=True)


@pytest.fixture(scope="session")
def postgres_admin() -> Iterator[str]:
    """A libpq URI of a PostgreSQL superuser connection."""
    conninfo = os.environ.get(PG_ADMIN_ENV, PG_ADMIN_DEFAULT)
    if _answers(conninfo):
        yield conninfo
        return
    with throwaway_cluster() as conninfo:
        yield conninfo


@contextmanager
def fresh_database(backend: str, data_dir: Path, request: pytest.FixtureRequest) -> Iterator[str]:
    """The SQLAlchemy URL of a new, empty database, dropped afterwards."""
    if backend == "sqlite":
        yield f"sqlite:///{data_dir / 'shocklab.db'}"
        return
    admin = request.getfixturevalue("postgres_admin")
    name = f"shocklab_test_{secrets.token_hex(6)}"
    with psycopg.connect(admin, autocommit=True) as conn:
        conn.execute(sql.SQL("CREATE DATABASE {}").format(sql.Identifier(name)))
    try:
        yield admin.replace("postgresql://", "postgresql+psycopg://").rsplit("/", 1)[0] + f"/{name}"
    finally:
        with psycopg.connect(admin, autocommit=True) as conn:
            conn.execute(
                sql.SQL("DROP DATABASE IF EXISTS {} WITH (FORCE)").format(sql.Identifier(name))
            )


@pytest.fixture(scope="module", params=BACKENDS)
def backend(request: pytest.FixtureRequest) -> str:
    """The database backend of this module's run: sqlite or postgresql."""
    return str(request.param)


@pytest.fixture(scope="module")
def settings_overrides() -> dict[str, Any]:
    """Settings a module changes for its server (override this fixture in the module)."""
    return {}


@pytest.fixture(scope="module", autouse=True)
def _hermetic_environment() -> Iterator[None]:
    """No SHOCKLAB_* variable of the developer's shell leaks into the tests' settings."""
    with pytest.MonkeyPatch.context() as mp:
        for name in list(os.environ):
            if name.startswith("SHOCKLAB_") and name != PG_ADMIN_ENV:
                mp.delenv(name)
        yield


@pytest.fixture(scope="module")
def make_settings(
    backend: str, request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[Callable[..., Settings]]:
    """Settings on a fresh database and data directory each call (dropped with the module)."""
    with ExitStack() as stack:

        def make(**overrides: Any) -> Settings:
            data_dir = tmp_path_factory.mktemp(f"data-{backend}")
            url = stack.enter_context(fresh_database(backend, data_dir, request))
            # The live rig stays off unless a test asks for it: servers run side by side.
            # No warm-up either: the tests' process has compiled the analysis already.
            # One worker process (not one per core): servers run side by side here.
            defaults = {"rig_port": 0, "warm_up": False, "worker_processes": 1}
            return Settings(data_dir=data_dir, database_url=url, **{**defaults, **overrides})

        yield make


@pytest.fixture(scope="module")
def settings(
    make_settings: Callable[..., Settings], settings_overrides: dict[str, Any]
) -> Settings:
    """The settings of this module's server."""
    return make_settings(**settings_overrides)


@dataclass
class LiveServer:
    """A uvicorn serving the app on a free port of 127.0.0.1."""

    url: str
    app: FastAPI

    @property
    def database(self) -> Database:
        """The app's database (its sessions carry the app's job queue)."""
        database: Database = self.app.state.database
        return database


@contextmanager
def running_server(settings: Settings) -> Iterator[LiveServer]:
    """Start the app under uvicorn in a thread; stop it (and its lifespan) afterwards."""
    app = create_app(settings)
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    config = uvicorn.Config(app, log_config=None, log_level="warning", lifespan="on")
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 60
    while not server.started:
        if not thread.is_alive():
            raise RuntimeError("the server did not start (see the log above)")
        if time.monotonic() > deadline:
            raise TimeoutError("the server did not start within 60 s")
        time.sleep(0.02)
    try:
        yield LiveServer(f"http://127.0.0.1:{port}", app)
    finally:
        server.should_exit = True
        thread.join(60)
        sock.close()


@pytest.fixture(scope="module")
def server(settings: Settings) -> Iterator[LiveServer]:
    """This module's live server, on its own fresh database."""
    with running_server(settings) as live:
        yield live


@pytest.fixture(scope="module")
def client(server: LiveServer) -> Iterator[httpx.Client]:
    """An HTTP client of the live server (generous: a first platform upload simulates its
    reference set, seconds on a busy machine)."""
    with httpx.Client(base_url=server.url, timeout=120) as http:
        yield http


@dataclass
class Tenant:
    """A workshop with an admin, a technician and a stand key, as request headers."""

    workshop_id: int
    name: str
    admin_id: int
    technician_id: int
    technician_email: str
    stand_id: int
    admin: dict[str, str]
    technician: dict[str, str]
    stand: dict[str, str]


def make_tenant(server: LiveServer) -> Tenant:
    """A new workshop with its people and a stand, written straight into the database."""
    name = f"workshop-{secrets.token_hex(4)}"
    with server.database.session() as session:
        workshop = WorkshopRepository(session).create(name)
        users = UserRepository(session, workshop.id)
        admin = users.create(f"admin@{name}.test", PASSWORD, Role.admin)
        tech = users.create(f"tech@{name}.test", PASSWORD, Role.technician)
        _, stand, key = StandKeyRepository(session, workshop.id).issue("stand-1")
        session.commit()
    signing_key, ttl = server.app.state.signing_key, timedelta(minutes=10)

    def bearer(user_id: int) -> dict[str, str]:
        return {"Authorization": f"Bearer {issue_token(signing_key, user_id, workshop.id, ttl)}"}

    return Tenant(
        workshop_id=workshop.id,
        name=name,
        admin_id=admin.id,
        technician_id=tech.id,
        technician_email=tech.email,
        stand_id=stand.id,
        admin=bearer(admin.id),
        technician=bearer(tech.id),
        stand={"X-API-Key": key},
    )


@pytest.fixture(scope="module")
def tenant(server: LiveServer) -> Tenant:
    """A workshop shared by the tests of a module."""
    return make_tenant(server)


@pytest.fixture(scope="module")
def other_tenant(server: LiveServer) -> Tenant:
    """A second workshop, whose objects the first must never see."""
    return make_tenant(server)


def random_vin() -> str:
    """A valid, random 17-character VIN."""
    alphabet = "ABCDEFGHJKLMNPRSTUVWXYZ0123456789"
    return "".join(secrets.choice(alphabet) for _ in range(17))


def wait_for(check: Callable[[], Any], timeout: float = 20.0, interval: float = 0.05) -> Any:
    """Poll until check() returns something truthy; fail after timeout seconds."""
    deadline = time.monotonic() + timeout
    while True:
        value = check()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"condition not met within {timeout} s")
        time.sleep(interval)
