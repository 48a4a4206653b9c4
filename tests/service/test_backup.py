"""shocklab db backup / restore: a consistent copy of the live SQLite database."""

from __future__ import annotations

import sqlite3
import threading
import time
from collections.abc import Callable
from pathlib import Path

import httpx
import pytest
from sqlalchemy import func, select
from typer.testing import CliRunner

from backend.cli.main import app as cli
from backend.settings import Settings
from backend.storage.database import Database
from backend.storage.migrations import current_revision, head_revision
from backend.storage.models import Vehicle
from tests.service.conftest import LiveServer, Tenant, random_vin, wait_for

pytestmark = pytest.mark.xdist_group("backup")

# Bounds of the writer running beside the backup.
WRITES, WRITE_SECONDS = 400, 20.0


def _env(settings: Settings) -> dict[str, str]:
    return {
        "SHOCKLAB_DATA_DIR": str(settings.data_dir),
        "SHOCKLAB_DATABASE_URL": settings.database_url,
    }


def _vehicles(database: Database) -> int:
    with database.session() as session:
        return session.scalar(select(func.count()).select_from(Vehicle)) or 0


def test_backup_while_writing_then_restore(
    backend: str,
    client: httpx.Client,
    server: LiveServer,
    settings: Settings,
    tenant: Tenant,
    make_settings: Callable[..., Settings],
    tmp_path: Path,
) -> None:
    runner = CliRunner()
    if backend == "postgresql":
        result = runner.invoke(cli, ["db", "backup", str(tmp_path / "x.db")], env=_env(settings))
        assert result.exit_code == 1
        assert "pg_dump" in result.stderr and "Traceback" not in result.output
        return

    written = threading.Event()
    stop = threading.Event()

    def write() -> None:
        deadline = time.monotonic() + WRITE_SECONDS
        with httpx.Client(base_url=server.url, headers=tenant.admin) as http:
            for i in range(WRITES):
                if stop.is_set() or time.monotonic() > deadline:
                    break
                assert http.post("/api/v1/vehicles", json={"vin": random_vin()}).is_success
                if i == 20:
                    written.set()

    writer = threading.Thread(target=write)
    writer.start()
    assert written.wait(10)
    before = _vehicles(server.database)
    backup = tmp_path / "backup.db"
    result = runner.invoke(cli, ["db", "backup", str(backup)], env=_env(settings))
    after = _vehicles(server.database)
    # The writer is still going after the backup, as it was before it.
    wait_for(lambda: _vehicles(server.database) > after)
    stop.set()
    writer.join()
    assert result.exit_code == 0, result.output

    with sqlite3.connect(backup) as copy:
        assert copy.execute("PRAGMA integrity_check").fetchone() == ("ok",)
        (saved,) = copy.execute("SELECT count(*) FROM vehicles").fetchone()
    assert before <= saved <= after

    again = runner.invoke(cli, ["db", "backup", str(backup)], env=_env(settings))
    assert again.exit_code == 1 and "already exists" in again.stderr

    target = make_settings()
    result = runner.invoke(cli, ["db", "restore", str(backup)], env=_env(target))
    assert result.exit_code == 0, result.output
    restored = Database(target.database_url)
    assert _vehicles(restored) == saved
    assert current_revision(restored.engine) == head_revision()
    restored.dispose()

    junk = tmp_path / "junk.db"
    junk.write_bytes(b"not a database at all" * 100)
    result = runner.invoke(cli, ["db", "restore", str(junk)], env=_env(target))
    assert result.exit_code == 1 and result.stderr.count("\n") == 1
