"""The engine and session factory, with SQLite configured for safety."""

from __future__ import annotations

import contextlib
import os
import threading
from pathlib import Path
from typing import Any

from sqlalchemy import Connection, Engine, create_engine, event
from sqlalchemy.engine import make_url
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import Session, sessionmaker

# Seconds a SQLite connection waits for another writer before giving up.
SQLITE_BUSY_TIMEOUT_S = 30


def sqlite_path(url: str) -> Path | None:
    """The database file of a SQLite URL, None for any other database."""
    parsed = make_url(url)
    if parsed.get_backend_name() != "sqlite" or not parsed.database:
        return None
    return Path(parsed.database)


def private_sqlite_file(path: Path) -> Path:
    """Make the SQLite file (and its WAL, shared-memory and journal files) owner-only.

    Created 0600 if missing: SQLite gives the files it adds beside a database the
    database's own mode, so they stay private too. Existing ones are set to 0600.
    """
    path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    os.close(os.open(path, os.O_WRONLY | os.O_CREAT, 0o600))
    for file in (path, *(path.with_name(path.name + s) for s in ("-wal", "-shm", "-journal"))):
        with contextlib.suppress(FileNotFoundError):
            file.chmod(0o600)
    return path


def make_engine(url: str) -> Engine:
    """An engine for the URL; SQLite gets WAL, synchronous=FULL, foreign keys, BEGIN IMMEDIATE."""
    path = sqlite_path(url)
    if path is None:
        return create_engine(url, pool_pre_ping=True)
    private_sqlite_file(path)
    engine = create_engine(url, connect_args={"timeout": SQLITE_BUSY_TIMEOUT_S})
    event.listen(engine, "connect", _sqlite_on_connect)
    _WriterTurn(engine)
    return engine


def make_read_engine(url: str) -> Engine | None:
    """For SQLite, an engine whose transactions only read and take no lock; else None.

    WAL lets readers run beside the one writer on a snapshot of their own, so a slow
    reader (an export, a report, a page) holds up nobody. query_only turns a write
    slipped into a read into an error instead of a transaction without the write turn.
    """
    if sqlite_path(url) is None:
        return None
    engine = create_engine(url, connect_args={"timeout": SQLITE_BUSY_TIMEOUT_S})
    event.listen(engine, "connect", _sqlite_on_connect_read_only)
    event.listen(engine, "begin", _sqlite_begin_deferred)
    return engine


def _sqlite_on_connect(dbapi_connection: Any, connection_record: Any) -> None:
    # The pysqlite recipe: stop the driver from issuing its own deferred BEGIN, so that
    # _sqlite_on_begin decides how transactions start.
    dbapi_connection.isolation_level = None
    cursor = dbapi_connection.cursor()
    try:
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute("PRAGMA synchronous=FULL")
        cursor.execute("PRAGMA foreign_keys=ON")
        cursor.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_S * 1000}")
    finally:
        cursor.close()


def _sqlite_on_connect_read_only(dbapi_connection: Any, connection_record: Any) -> None:
    _sqlite_on_connect(dbapi_connection, connection_record)
    cursor = dbapi_connection.cursor()
    try:
        cursor.execute("PRAGMA query_only=ON")
    finally:
        cursor.close()


def _sqlite_begin_deferred(connection: Connection) -> None:
    # A deferred transaction that only reads never asks for the write lock.
    connection.exec_driver_sql("BEGIN")


class _WriterTurn:
    """The engine's transactions take SQLite's write lock up front, one at a time.

    BEGIN IMMEDIATE: a deferred transaction that reads, then writes, fails with
    SQLITE_BUSY (no busy wait) when another connection wrote in between. The threads of
    this process queue on a lock before it rather than in SQLite's busy handler, which
    polls with sleeps of up to 100 ms and is not fair: with 8 uploads at once some waited
    2.4 s for the lock (median 9 ms). Other processes still meet the busy timeout. The
    turn belongs to the connection, not the thread: a request's session may end in
    another thread than it began.
    """

    _KEY = "shocklab_write_turn"

    def __init__(self, engine: Engine) -> None:
        self._lock = threading.Lock()
        event.listen(engine, "begin", self.begin)
        event.listen(engine, "commit", self.end)
        event.listen(engine, "rollback", self.end)
        # A connection handed back or thrown away without either still passes it on.
        event.listen(engine.pool, "checkin", self._released)
        event.listen(engine.pool, "invalidate", self._released)

    def begin(self, connection: Connection) -> None:
        if not self._lock.acquire(timeout=SQLITE_BUSY_TIMEOUT_S):
            raise OperationalError(
                "BEGIN IMMEDIATE", None, Exception("database is locked by this process")
            )
        connection.info[self._KEY] = True
        try:
            connection.exec_driver_sql("BEGIN IMMEDIATE")
        except BaseException:
            self.end(connection)
            raise

    def end(self, connection: Connection) -> None:
        self._pass_on(connection.info)

    def _released(self, dbapi_connection: Any, record: Any, *exc: Any) -> None:
        if record is not None:
            self._pass_on(record.info)

    def _pass_on(self, info: dict[Any, Any]) -> None:
        if info.pop(self._KEY, False):
            self._lock.release()


class Database:
    """One engine and its session factory."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.engine = make_engine(url)
        # Objects stay readable after commit: routes serialise what they just wrote.
        self.sessions: sessionmaker[Session] = sessionmaker(self.engine, expire_on_commit=False)
        self._read_engine = make_read_engine(url)
        self.read_sessions: sessionmaker[Session] = (
            self.sessions
            if self._read_engine is None
            else sessionmaker(self._read_engine, expire_on_commit=False)
        )

    def session(self) -> Session:
        """A new session; use it as a context manager."""
        return self.sessions()

    def read_session(self) -> Session:
        """A new session for reading only (on SQLite it cannot write and takes no lock)."""
        return self.read_sessions()

    def dispose(self) -> None:
        """Close the pooled connections."""
        self.engine.dispose()
        if self._read_engine is not None:
            self._read_engine.dispose()
