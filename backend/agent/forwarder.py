"""The agent's loop: take finished exports into the spool, send them in order, file them."""

from __future__ import annotations

import hashlib
import logging
import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from backend.agent.convert import (
    ConversionError,
    Converted,
    convert_export,
    describe_error,
    validate,
)
from backend.agent.mapping import Mapping
from backend.agent.spool import Export, Spool
from backend.agent.uploader import (
    Answer,
    backoff_s,
    gzipped,
    idempotency_key,
    make_client,
    send,
)
from backend.agent.watcher import FinishedRule, FolderWatcher
from backend.diagnostics.recording import RecordingError

log = logging.getLogger("shocklab.agent")


@dataclass(frozen=True)
class AgentConfig:
    """Everything the agent is started with."""

    watch: Path
    spool: Path
    url: str
    key: str
    mapping: Mapping | None = None
    given: dict[str, str] = field(default_factory=dict)
    rule: FinishedRule = field(default_factory=FinishedRule)
    pattern: str = "*"
    poll_s: float = 1.0
    first_backoff_s: float = 1.0
    max_backoff_s: float = 300.0
    # The service analyses an upload before it answers: a busy one takes a while.
    timeout_s: float = 120.0


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


class Agent:
    """One stand's agent: a folder, a spool and the service it forwards to."""

    def __init__(self, config: AgentConfig) -> None:
        self.config = config
        self.spool = Spool(config.spool)
        self.watcher = FolderWatcher(config.watch, config.rule, config.pattern)
        self._client = make_client(config.url, config.key, config.timeout_s)
        self._next_try = 0.0

    def close(self) -> None:
        """Close the HTTP client and the spool."""
        self._client.close()
        self.spool.close()

    def run(self, stop: threading.Event) -> None:
        """Work until `stop` is set; every step is safe to be interrupted by a crash."""
        counts = self.spool.counts()
        log.info(
            "watching %s; spool %s (%d waiting, %d sent, %d rejected); sending to %s",
            self.config.watch,
            self.config.spool,
            counts["waiting"],
            counts["sent"],
            counts["rejected"],
            self.config.url,
        )
        while not stop.is_set():
            try:
                self.step()
            except Exception:  # e.g. a locked spool: the next round tries again
                log.exception("unexpected error; trying again in %.0f s", self.config.max_backoff_s)
                stop.wait(self.config.max_backoff_s)
            stop.wait(self.config.poll_s)
        log.info("stopped; %d exports still waiting", self.spool.counts()["waiting"])

    def step(self) -> None:
        """One round: file what was finished, take in new exports, send what is due."""
        self.file_finished()
        self.take_in_finished()
        self.send_due()

    # --- arrival ------------------------------------------------------------------

    def take_in_finished(self) -> None:
        """Spool every finished export not spooled yet (committed before anything else)."""
        try:
            paths = self.watcher.finished()
        except OSError as exc:
            log.error("cannot read the folder %s: %s", self.config.watch, exc.strerror or exc)
            return
        for path in paths:
            try:
                self._take_in(path)
            except OSError as exc:  # gone or locked meanwhile: seen again next round
                log.warning("cannot read %s yet: %s", path.name, exc.strerror or exc)

    def _take_in(self, path: Path) -> None:
        st = path.stat()
        known = self.spool.unfiled(path.name)
        if any((e.source_size, e.source_mtime_ns) == (st.st_size, st.st_mtime_ns) for e in known):
            return
        data = path.read_bytes()
        sha = _sha256(data)
        if any(e.source_sha256 == sha for e in known):
            return
        args = (path.name, data, sha, st.st_size, st.st_mtime_ns)
        try:
            conv = self._convert(data, path.name)
        except (ConversionError, RecordingError) as exc:
            export = self.spool.take_in(*args, reason=describe_error(exc))
            log.error("rejected %s: %s", path.name, export.reason)
            self._file(export)
            return
        assert conv.vin is not None
        # Compressed once, at take-in: every retry sends the same bytes.
        recording_name, recording = gzipped(conv.filename, conv.data)
        export = self.spool.take_in(
            *args,
            recording=recording,
            recording_name=recording_name,
            vin=conv.vin,
            idempotency_key=idempotency_key(conv.data, conv.vin, None),
        )
        rec = conv.recording
        log.info(
            "took in %s: wheel %s of VIN %s, %.1f s at %.0f Hz (%d waiting)",
            path.name,
            rec.meta.wheel,
            conv.vin,
            rec.duration_s,
            rec.sample_rate_hz,
            self.spool.counts()["waiting"],
        )

    def _convert(self, data: bytes, name: str) -> Converted:
        conv = convert_export(data, name, self.config.mapping, self.config.given)
        for issue in validate(conv):
            log.warning("%s: %s", name, issue.message)
        if not conv.vin:
            raise ConversionError(
                "no_vin", "no VIN: neither the mapping nor the file gives the vehicle's VIN"
            )
        return conv

    # --- sending ------------------------------------------------------------------

    def send_due(self) -> None:
        """Send waiting exports, oldest first, until one fails or none is left."""
        while time.monotonic() >= self._next_try:
            export = self.spool.next_waiting()
            if export is None:
                return
            answer = send(
                self._client,
                export.recording_name or export.source_name,
                self.spool.recording(export.id),
                {"vin": export.vin or ""},
                export.idempotency_key or "",
            )
            if not self._settle(export, answer):
                return

    def _settle(self, export: Export, answer: Answer) -> bool:
        """Record the answer; whether the next export may be sent now."""
        name = export.source_name
        if answer.kind == "stored":
            body = answer.body or {}
            self.spool.mark_sent(export.id, body.get("id"))
            again = " (the service had it already)" if answer.status == 200 else ""
            log.info(
                "sent %s: stored as measurement %s in test session %s%s",
                name,
                body.get("id"),
                body.get("test_session_id"),
                again,
            )
        elif answer.kind == "refused":
            reason = f"the service refused it: {answer.why}"
            self.spool.mark_rejected(export.id, reason)
            log.error("rejected %s: %s", name, reason)
        else:
            attempts = self.spool.failed_attempt(export.id, answer.why)
            cap = self.config.max_backoff_s
            delay = (
                cap
                if answer.kind == "setup"
                else backoff_s(attempts, self.config.first_backoff_s, cap, answer.retry_after_s)
            )
            self._next_try = time.monotonic() + delay
            hint = " (check the stand key and the URL)" if answer.kind == "setup" else ""
            log.warning(
                "could not send %s: %s%s; attempt %d, trying again in %.0f s",
                name,
                answer.why,
                hint,
                attempts,
                delay,
            )
            return False
        self._file(self.spool.get(export.id))
        return True

    # --- filing -------------------------------------------------------------------

    def file_finished(self) -> None:
        """Move the files of sent and rejected exports that are still in the folder."""
        for export in self.spool.to_file():
            self._file(export)

    def _file(self, export: Export) -> None:
        """Move the export to sent/ or rejected/ (a reason file beside a rejected one)."""
        spool = self.spool
        folder = spool.sent_dir if export.state == "sent" else spool.rejected_dir
        src = self.config.watch / export.source_name
        try:
            dest = _destination(folder, export)
            here = src.is_file() and _sha256(src.read_bytes()) == export.source_sha256
            if dest.exists():  # moved before a crash, or the same export filed before
                if here:
                    src.unlink()
            elif here:
                os.replace(src, dest)
            else:  # the folder's file changed or went: keep what arrived
                dest.write_bytes(spool.source(export.id))
            if export.state == "rejected":
                dest.with_name(dest.name + ".reason.txt").write_text(
                    f"{export.reason}\n", encoding="utf-8"
                )
            marker = self.watcher.marker_of(src)
            if marker is not None:
                marker.unlink(missing_ok=True)
        except OSError as exc:  # e.g. the stand software still holds it open (Windows)
            log.warning("cannot move %s yet: %s", export.source_name, exc.strerror or exc)
            return
        spool.mark_filed(export.id)


def _destination(folder: Path, export: Export) -> Path:
    """Where the export goes: its own name, or with its spool number if that name is taken."""
    plain = folder / export.source_name
    if not plain.exists() or _sha256(plain.read_bytes()) == export.source_sha256:
        return plain
    stem, dot, ext = export.source_name.rpartition(".")
    numbered = f"{stem} ({export.id}).{ext}" if dot else f"{export.source_name} ({export.id})"
    return folder / numbered
