"""The database: SQLite safety settings in effect, migrations agreeing with the models."""

from __future__ import annotations

import sqlite3
from collections.abc import Callable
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
