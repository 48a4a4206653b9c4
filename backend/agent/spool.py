"""The agent's durable spool: one SQLite file that holds every export from its arrival on.

An export is written here (its bytes and its converted recording) and committed before
anything else happens to it; it leaves the `waiting` state only when the service has
stored it (`sent`) or a rule says the service never will (`rejected`). Rows are taken in
arrival order (their id).
"""

from __future__ import annotations

import sqlite3
from collections.abc import Iterator
from contextlib import closing, contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Literal

SPOOL_FILE = "spool.sqlite"
SENT_DIR = "sent"
REJECTED_DIR = "rejected"
State = Literal["waiting", "sent", "rejected"]

_SCHEMA = """
CREATE TABLE IF NOT EXISTS exports (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    source_name TEXT NOT NULL,
    source_sha256 TEXT NOT NULL,
    source_size INTEGER NOT NULL,
    source_mtime_ns INTEGER NOT NULL,
    source BLOB NOT NULL,
    arrived_at TEXT NOT NULL,
    state TEXT NOT NULL CHECK (state IN ('waiting', 'sent', 'rejected')),
    recording BLOB,
    recording_name TEXT,
    vin TEXT,
    idempotency_key TEXT,
    attempts INTEGER NOT NULL DEFAULT 0,
    last_error TEXT,
    reason TEXT,
    finished_at TEXT,
    measurement_id INTEGER,
    filed INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX IF NOT EXISTS exports_unfiled ON exports (source_name) WHERE filed = 0;
"""


@dataclass(frozen=True)
class Export:
    """One spooled export and what became of it so far."""

    id: int
    source_name: str
    source_sha256: str
    source_size: int
    source_mtime_ns: int
    arrived_at: str
    state: State
    recording_name: str | None
    vin: str | None
    idempotency_key: str | None
    attempts: int
    last_error: str | None
    reason: str | None
    finished_at: str | None
    measurement_id: int | None
    filed: bool


_COLUMNS = ", ".join(Export.__dataclass_fields__)


def _now() -> str:
    return datetime.now(UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z")


class Spool:
    """The spool directory: spool.sqlite, and sent/ and rejected/ for the filed exports."""

    def __init__(self, directory: Path) -> None:
        self.directory = directory
        self.sent_dir = directory / SENT_DIR
        self.rejected_dir = directory / REJECTED_DIR
        directory.mkdir(parents=True, exist_ok=True)
        self.sent_dir.mkdir(exist_ok=True)
        self.rejected_dir.mkdir(exist_ok=True)
        self._db = sqlite3.connect(directory / SPOOL_FILE, timeout=30, isolation_level=None)
        # WAL lets `agent status` read while the agent writes; FULL syncs every commit,
        # so a power cut cannot lose an export that was taken in.
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=FULL")
        self._db.executescript(_SCHEMA)

    @classmethod
    def open_existing(cls, directory: Path) -> Spool:
        """The spool of a directory that must already hold one (for `agent status`)."""
        if not (directory / SPOOL_FILE).is_file():
            raise FileNotFoundError(f"{directory} holds no agent spool ({SPOOL_FILE})")
        return cls(directory)

    def close(self) -> None:
        """Close the database."""
        self._db.close()

    @contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        self._db.execute("BEGIN IMMEDIATE")
        try:
            yield self._db
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")

    def _select(self, where: str, args: tuple[object, ...] = ()) -> list[Export]:
        with closing(self._db.execute(f"SELECT {_COLUMNS} FROM exports {where}", args)) as cur:
            rows = cur.fetchall()
        return [Export(*r[:-1], filed=bool(r[-1])) for r in rows]

    def take_in(
        self,
        name: str,
        source: bytes,
        sha256: str,
        size: int,
        mtime_ns: int,
        *,
        recording: bytes | None = None,
        recording_name: str | None = None,
        vin: str | None = None,
        idempotency_key: str | None = None,
        reason: str | None = None,
    ) -> Export:
        """Record an arrived export: waiting with its recording, or rejected with the reason."""
        state = "rejected" if reason is not None else "waiting"
        with self._transaction() as db:
            cur = db.execute(
                "INSERT INTO exports (source_name, source_sha256, source_size, source_mtime_ns,"
                " source, arrived_at, state, recording, recording_name, vin, idempotency_key,"
                " reason, finished_at) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    name,
                    sha256,
                    size,
                    mtime_ns,
                    source,
                    _now(),
                    state,
                    recording,
                    recording_name,
                    vin,
                    idempotency_key,
                    reason,
                    _now() if reason is not None else None,
                ),
            )
            new_id = cur.lastrowid
        return self.get(int(new_id or 0))

    def get(self, export_id: int) -> Export:
        """One export by id."""
        return self._select("WHERE id = ?", (export_id,))[0]

    def unfiled(self, name: str) -> list[Export]:
        """Exports of this file name whose file has not been moved out of the folder yet."""
        return self._select("WHERE filed = 0 AND source_name = ? ORDER BY id", (name,))

    def next_waiting(self) -> Export | None:
        """The oldest export still to send."""
        rows = self._select("WHERE state = 'waiting' ORDER BY id LIMIT 1")
        return rows[0] if rows else None

    def recording(self, export_id: int) -> bytes:
        """The converted recording of an export, as it is sent (gzip-compressed)."""
        row = self._db.execute("SELECT recording FROM exports WHERE id = ?", (export_id,))
        return bytes(row.fetchone()[0])

    def source(self, export_id: int) -> bytes:
        """The export's original bytes, as they arrived."""
        row = self._db.execute("SELECT source FROM exports WHERE id = ?", (export_id,))
        return bytes(row.fetchone()[0])

    def failed_attempt(self, export_id: int, why: str) -> int:
        """Count a failed attempt; the number of attempts so far."""
        with self._transaction() as db:
            db.execute(
                "UPDATE exports SET attempts = attempts + 1, last_error = ? WHERE id = ?",
                (why, export_id),
            )
        return self.get(export_id).attempts

    def mark_sent(self, export_id: int, measurement_id: int | None) -> None:
        """The service has stored it."""
        with self._transaction() as db:
            db.execute(
                "UPDATE exports SET state = 'sent', measurement_id = ?, finished_at = ?,"
                " attempts = attempts + 1, last_error = NULL WHERE id = ? AND state = 'waiting'",
                (measurement_id, _now(), export_id),
            )

    def mark_rejected(self, export_id: int, reason: str) -> None:
        """The service will never store it."""
        with self._transaction() as db:
            db.execute(
                "UPDATE exports SET state = 'rejected', reason = ?, finished_at = ?,"
                " attempts = attempts + 1 WHERE id = ? AND state = 'waiting'",
                (reason, _now(), export_id),
            )

    def mark_filed(self, export_id: int) -> None:
        """Its file is in sent/ or rejected/: the spool keeps the record, not the bytes."""
        with self._transaction() as db:
            db.execute(
                "UPDATE exports SET filed = 1, source = x'', recording = NULL WHERE id = ?",
                (export_id,),
            )

    def to_file(self) -> list[Export]:
        """Finished exports whose file is still to be moved (after a crash in between)."""
        return self._select("WHERE filed = 0 AND state != 'waiting' ORDER BY id")

    def counts(self) -> dict[str, int]:
        """How many exports are waiting, sent and rejected."""
        out = {"waiting": 0, "sent": 0, "rejected": 0}
        for state, n in self._db.execute("SELECT state, count(*) FROM exports GROUP BY state"):
            out[state] = n
        return out

    def listing(self, state: State, limit: int) -> list[Export]:
        """Exports in a state: the waiting ones oldest first, the others newest first."""
        order = "id" if state == "waiting" else "id DESC"
        return self._select(f"WHERE state = ? ORDER BY {order} LIMIT ?", (state, limit))
