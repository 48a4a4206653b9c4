"""The agent's parts on their own: finished-file rules, the spool's order, reading answers."""

from __future__ import annotations

import gzip
import os
from datetime import UTC, datetime, timedelta
from email.utils import format_datetime
from pathlib import Path

import httpx
import pytest

from backend.agent.spool import Spool
from backend.agent.uploader import backoff_s, gzipped, judge, retry_after_s
from backend.agent.watcher import FinishedRule, FolderWatcher


class _Clock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


def test_a_file_is_finished_once_its_size_stays_unchanged(tmp_path: Path) -> None:
    clock = _Clock()
    watcher = FolderWatcher(tmp_path, FinishedRule("stable", settle_s=2.0), "*.csv", clock)
    export = tmp_path / "run FL.csv"
    export.write_bytes(b"t;z\n")
    (tmp_path / "run FR.csv.part").write_bytes(b"half")
    (tmp_path / "notes.txt").write_bytes(b"not an export")
    assert watcher.finished() == []
    clock.now += 1.5
    with export.open("ab") as f:  # the stand is still writing
        f.write(b"0;1\n")
    assert watcher.finished() == []
    clock.now += 1.9
    assert watcher.finished() == []
    clock.now += 0.2
    assert watcher.finished() == [export]


def test_marker_rule_and_arrival_order(tmp_path: Path) -> None:
    watcher = FolderWatcher(tmp_path, FinishedRule("marker", marker_suffix=".done"))
    first, second = tmp_path / "b.csv", tmp_path / "a.csv"
    first.write_bytes(b"1")
    second.write_bytes(b"2")
    os.utime(first, ns=(1_000_000_000, 1_000_000_000))
    os.utime(second, ns=(2_000_000_000, 2_000_000_000))
    assert watcher.finished() == []
    (tmp_path / "a.csv.done").touch()
    assert watcher.finished() == [second]
    (tmp_path / "b.csv.done").touch()
    assert watcher.finished() == [first, second]  # oldest first, not by name
    assert watcher.marker_of(first) == tmp_path / "b.csv.done"


def test_spool_keeps_arrival_order_and_survives_reopening(tmp_path: Path) -> None:
    spool = Spool(tmp_path / "spool")
    a = spool.take_in("a.csv", b"A", "sa", 1, 1, recording=b"ra", vin="V", idempotency_key="k1")
    spool.take_in("b.csv", b"B", "sb", 1, 1, reason="the mapping cannot convert it")
    c = spool.take_in("c.csv", b"C", "sc", 1, 1, recording=b"rc", vin="V", idempotency_key="k3")
    assert spool.failed_attempt(a.id, "network error: refused") == 1
    spool.close()
    spool = Spool(tmp_path / "spool")  # a restart
    head = spool.next_waiting()
    assert head is not None and head.id == a.id and head.last_error == "network error: refused"
    spool.mark_sent(a.id, 17)
    next_one = spool.next_waiting()
    assert next_one is not None and next_one.id == c.id
    assert spool.recording(c.id) == b"rc" and spool.source(c.id) == b"C"
    assert spool.counts() == {"waiting": 1, "sent": 1, "rejected": 1}
    assert [e.source_name for e in spool.to_file()] == ["a.csv", "b.csv"]
    spool.mark_filed(a.id)
    assert [e.source_name for e in spool.to_file()] == ["b.csv"]
    assert spool.source(a.id) == b""  # filed: sent/ holds the bytes, the spool the record
    spool.close()


def _response(status: int, headers: dict[str, str] | None = None, **body: object) -> httpx.Response:
    return httpx.Response(status, headers=headers, json=body or None)


def test_answers_retry_wait_for_a_fixed_setup_or_refuse() -> None:
    assert judge(_response(201, id=1)).kind == "stored"
    assert judge(_response(200, id=1)).kind == "stored"
    for status in (500, 502, 503, 408, 429):
        assert judge(_response(status)).kind == "retry", status
    for status in (401, 403, 404):
        assert judge(_response(status)).kind == "setup", status
    refused = judge(
        _response(
            422,
            error={"message": "bad column", "detail": {"line": 7, "code": "unknown_column"}},
        )
    )
    assert (refused.kind, refused.why) == ("refused", "bad column (line 7) [unknown_column]")
    assert judge(_response(413)).kind == "refused"
    assert judge(_response(429, {"Retry-After": "30"})).retry_after_s == 30.0


def test_retry_after_and_backoff() -> None:
    later = datetime.now(UTC) + timedelta(seconds=120)
    assert retry_after_s(format_datetime(later, usegmt=True)) == pytest.approx(120, abs=5)
    assert retry_after_s("soon") is None and retry_after_s(None) is None
    assert [backoff_s(n, 1.0, 300.0, None) for n in (1, 2, 3, 9, 10)] == [1, 2, 4, 256, 300]
    assert backoff_s(3, 1.0, 300.0, 45.0) == 45.0


def test_recordings_are_sent_gzipped_once_and_the_same_bytes_every_time() -> None:
    csv = b"# format: stand-recording/1\n" + b"0.001,0.000001,2055.1\n" * 5000
    name, sent = gzipped("rl.csv", csv)
    assert name == "rl.csv.gz" and gzip.decompress(sent) == csv
    assert len(sent) < len(csv) / 10
    assert gzipped("rl.csv", csv) == (name, sent)  # a retry's key names the same bytes
    assert gzipped(name, sent) == (name, sent)  # a gzipped export is sent as it is
