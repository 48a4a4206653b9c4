"""The database: SQLite safety settings in effect, migrations agreeing with the models."""

from __future__ import annotations

import sqlite3
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from itertools import pairwise
from pathlib import Path

import pytest
from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import text

from backend.settings import Settings
from backend.storage.database import SQLITE_BUSY_TIMEOUT_S, Database, sqlite_path
from backend.storage.migrations import (
    alembic_config,
    current_revision,
    head_revision,
    include_name,
    upgrade,
)
from backend.storage.models import Base

pytestmark = pytest.mark.xdist_group("database")


def test_migrations_agree_with_models(make_settings: Callable[..., Settings]) -> None:
    database = Database(make_settings().database_url)
    assert current_revision(database.engine) is None
    assert upgrade(database.engine) == head_revision()
    assert current_revision(database.engine) == head_revision()
    with database.engine.connect() as conn:
        context = MigrationContext.configure(
            conn, opts={"compare_type": True, "include_name": include_name}
        )
        assert compare_metadata(context, Base.metadata) == []
    database.dispose()


def test_downgrade_and_upgrade_again(make_settings: Callable[..., Settings]) -> None:
    database = Database(make_settings().database_url)
    upgrade(database.engine)
    config = alembic_config()
    with database.engine.begin() as conn:
        config.attributes["connection"] = conn
        command.downgrade(config, "base")
    assert current_revision(database.engine) is None
    upgrade(database.engine)
    assert upgrade(database.engine) == current_revision(database.engine)  # a no-op at head
    database.dispose()


def test_sqlite_pragmas_in_effect(tmp_path: Path) -> None:
    database = Database(Settings(data_dir=tmp_path).database_url)
    with database.engine.connect() as conn:
        pragmas = {
            name: conn.exec_driver_sql(f"PRAGMA {name}").scalar()
            for name in ("journal_mode", "synchronous", "foreign_keys", "busy_timeout")
        }
    assert pragmas == {
        "journal_mode": "wal",
        "synchronous": 2,  # FULL
        "foreign_keys": 1,
        "busy_timeout": SQLITE_BUSY_TIMEOUT_S * 1000,
    }
    database.dispose()


def test_sqlite_transactions_take_the_write_lock_up_front(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path)
    database = Database(settings.database_url)
    upgrade(database.engine)
    path = sqlite_path(settings.database_url)
    assert path is not None
    with database.session() as session:
        session.execute(text("SELECT count(*) FROM workshops"))  # only a read so far
        other = sqlite3.connect(path, timeout=0, isolation_level=None)
        with pytest.raises(sqlite3.OperationalError, match="locked"):
            other.execute("BEGIN IMMEDIATE")
        other.close()
    database.dispose()


def test_sqlite_write_turns_pass_on_at_commit_and_rollback(tmp_path: Path) -> None:
    # Eight threads at once, each holding its transaction open for a while; half of them
    # roll back. They queue for the write lock in this process: each turn is passed on
    # when its transaction ends either way (else the next waits out the busy timeout and
    # fails), and no two transactions overlap.
    settings = Settings(data_dir=tmp_path)
    database = Database(settings.database_url)
    upgrade(database.engine)
    spans: list[tuple[float, float]] = []

    def transaction(n: int) -> None:
        with database.session() as session:
            session.execute(
                text("INSERT INTO workshops (name, created_at) VALUES (:n, '2026-12-12')"),
                {"n": f"w{n}"},
            )
            start = time.monotonic()  # in the transaction: it holds the write lock
            time.sleep(0.02)
            end = time.monotonic()
            session.commit() if n % 2 else session.rollback()
            spans.append((start, end))

    with ThreadPoolExecutor(8) as pool:
        list(pool.map(transaction, range(8)))
    spans.sort()
    assert len(spans) == 8
    assert all(a_end <= b_start for (_, a_end), (b_start, _) in pairwise(spans))
    with database.session() as session:
        names = session.execute(text("SELECT name FROM workshops ORDER BY name")).scalars()
        assert list(names) == ["w1", "w3", "w5", "w7"]
    database.dispose()


def test_sqlite_write_turn_passes_on_when_another_thread_ends_the_transaction(
    tmp_path: Path,
) -> None:
    # FastAPI may close a request's session in another thread than the one that used it.
    database = Database(Settings(data_dir=tmp_path).database_url)
    upgrade(database.engine)
    with ThreadPoolExecutor(1) as first, ThreadPoolExecutor(1) as second:
        session = database.session()
        first.submit(session.execute, text("SELECT count(*) FROM workshops")).result()
        second.submit(session.close).result()
    with database.session() as other:
        assert other.execute(text("SELECT count(*) FROM workshops")).scalar_one() == 0
    database.dispose()


def test_postgresql_keeps_gzip_recordings_out_of_toast_compression(
    backend: str, make_settings: Callable[..., Settings]
) -> None:
    database = Database(make_settings().database_url)
    try:
        upgrade(database.engine)
        # On SQLite the migration has nothing to set, and must still reach head.
        assert current_revision(database.engine) == head_revision()
        with database.engine.connect() as conn:
            if conn.dialect.name != "postgresql":
                assert backend == "sqlite"
                return
            storage = conn.execute(
                text(
                    "SELECT attstorage FROM pg_attribute WHERE attrelid = "
                    "'measurements'::regclass AND attname = 'recording_gz'"
                )
            ).scalar_one()
        assert storage == "e"  # EXTERNAL: out of line, not compressed again
    finally:
        database.dispose()
