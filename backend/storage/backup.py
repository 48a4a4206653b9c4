"""Online backup and restore of the embedded SQLite database (sqlite3's backup API)."""

from __future__ import annotations

import contextlib
import os
import sqlite3
from pathlib import Path

from backend.storage.database import SQLITE_BUSY_TIMEOUT_S, private_sqlite_file


def _connect(path: Path) -> contextlib.closing[sqlite3.Connection]:
    return contextlib.closing(sqlite3.connect(path, timeout=SQLITE_BUSY_TIMEOUT_S))


def _check(conn: sqlite3.Connection, what: Path) -> None:
    try:
        (verdict,) = conn.execute("PRAGMA integrity_check").fetchone()
    except sqlite3.DatabaseError as exc:  # "file is not a database"
        raise ValueError(f"{what}: {exc}") from exc
    if verdict != "ok":
        raise ValueError(f"{what}: the database is damaged ({verdict})")
    if (
        conn.execute("SELECT 1 FROM sqlite_master WHERE name = 'alembic_version'").fetchone()
        is None
    ):
        raise ValueError(f"{what}: not a ShockLab database (no alembic_version table)")


def backup_sqlite(database: Path, destination: Path) -> None:
    """Copy the live database to a new file: one consistent snapshot, writers keep going."""
    if not database.is_file():
        raise FileNotFoundError(f"{database}: no database to back up")
    if destination.exists():
        raise FileExistsError(f"{destination} already exists; choose a new file name")
    partial = destination.with_name(destination.name + ".partial")
    partial.unlink(missing_ok=True)
    try:
        # Password hashes, key digests and every recording: readable by the owner only.
        private_sqlite_file(partial)
        with _connect(database) as src, _connect(partial) as dst:
            # All pages in one step, so the copy is a single snapshot of the source.
            src.backup(dst, pages=-1)
            _check(dst, destination)
        os.replace(partial, destination)
    finally:
        partial.unlink(missing_ok=True)


def restore_sqlite(source: Path, database: Path) -> None:
    """Replace the database's content with a backup; the swap is one write transaction."""
    if not source.is_file():
        raise FileNotFoundError(f"{source}: no such backup file")
    with _connect(source) as src:
        _check(src, source)
        private_sqlite_file(database)
        with _connect(database) as dst:
            src.backup(dst, pages=-1)
