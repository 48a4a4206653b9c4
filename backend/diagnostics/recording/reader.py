"""`read_recording`: bytes to a validated Recording, or one RecordingError naming the rule."""

from __future__ import annotations

from pathlib import Path

from backend.diagnostics.recording import limits
from backend.diagnostics.recording.csv_document import parse_csv
from backend.diagnostics.recording.errors import RecordingError, RecordingIssue
from backend.diagnostics.recording.json_document import parse_json
from backend.diagnostics.recording.text import BOM, check_text, gunzip, is_gzip
from backend.diagnostics.recording.validation import validate_signals
from backend.i18n import Msg
from models.recording import Recording


def read_recording(
    data: bytes,
    filename: str | None = None,
    max_bytes: int | None = None,
    self_test: bool = False,
) -> tuple[Recording, list[RecordingIssue]]:
    """Parse and validate one stand-recording/1 file (CSV or JSON, plain or gzip).

    Parameters
    ----------
    data : bytes
        The file's bytes; gzip is recognised by its magic bytes, not by the name.
    filename : str, optional
        Only a hint: a document that does not start with ``{`` is read as CSV unless
        the name ends in ``.json`` (or ``.json.gz``).
    max_bytes : int, optional
        Reject (``too_large``) data larger than this, before or after decompression.
        Without it decompression stops at `DEFAULT_MAX_DECOMPRESSED_BYTES`.
    self_test : bool
        An empty-plate run of the stand's self-test: no wheel, so `wheel` and
        `plate_mass_kg` are optional and the static wheel load is not checked; every
        other rule applies.

    Returns
    -------
    (Recording, list of RecordingIssue)
        The recording in SI units and the warnings; raises `RecordingError` otherwise.
    """
    raw = bytes(data)
    if max_bytes is not None and len(raw) > max_bytes:
        raise RecordingError(
            "too_large",
            Msg(
                "the file has {value} bytes, more than the limit of {max_bytes}",
                value=len(raw),
                max_bytes=max_bytes,
            ),
            found=f"{len(raw)} bytes",
        )
    if is_gzip(raw):
        limit = limits.DEFAULT_MAX_DECOMPRESSED_BYTES if max_bytes is None else max_bytes
        raw = gunzip(raw, limit)
    if raw.startswith(BOM):
        raw = raw[len(BOM) :]
    if not raw.strip():
        raise RecordingError("empty_file", Msg("the file is empty"))
    check_text(raw)
    start = raw.lstrip()[:1]
    name = (filename or "").lower().removesuffix(".gz")
    if start in (b"{", b"[") or (name.endswith(".json") and start != b"#"):
        meta, channels, where = parse_json(raw, self_test)
    else:
        meta, channels, where = parse_csv(raw, self_test)
    issues = validate_signals(meta, channels, where, self_test)
    return Recording(meta=meta, channels=channels), issues


def read_recording_file(
    path: str | Path, self_test: bool = False
) -> tuple[Recording, list[RecordingIssue]]:
    """Read and validate a recording file from disk (see `read_recording`)."""
    p = Path(path)
    return read_recording(p.read_bytes(), filename=p.name, self_test=self_test)
