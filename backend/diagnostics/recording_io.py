"""Readers for stand-recording/1 files (CSV or JSON, plain or gzip) with complete validation.

`read_recording` either returns a `Recording` that satisfies every rule of
shared/spec/recording-format.md (plus warnings that do not reject it) or raises one
`RecordingError` naming the rule (a stable snake-case code, see `ERROR_CODES`), the
1-based physical line of the (decompressed) file or the JSON path, and what was found.

Thresholds the format leaves open are module constants below, each with its reason.
The CSV data block is parsed by one compiled pass over the bytes (numba, like the
cycle detector), because per-row Python or np.loadtxt costs several ms per 20 s file.
"""

from __future__ import annotations

import json
import re
import zlib
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import NDArray

from backend.diagnostics.errors import CodedError
from models.harmonics import cycle_edges_s
from models.recording import (
    ALL_COLUMNS,
    FORMAT_ID,
    MODES,
    OPTIONAL_COLUMNS,
    REQUIRED_COLUMNS,
    WHEELS,
    Recording,
    RecordingMeta,
)
from models.vehicle import G

__all__ = [
    "ERROR_CODES",
    "WARNING_CODES",
    "RecordingError",
    "RecordingIssue",
    "read_recording",
    "read_recording_file",
    "rest_end_index",
    "static_reaction_n",
]

# --- limits and thresholds -------------------------------------------------------------

# Guard against gzip bombs when the caller sets no max_bytes: a valid recording
# (600,000 rows of 6 columns) is far below this.
DEFAULT_MAX_DECOMPRESSED_BYTES = 256 * 1024 * 1024
# A metadata block longer than this is not a recording (and would cost a slow loop).
MAX_META_LINES = 1000
MAX_DURATION_S = 120.0
MIN_DURATION_S = 1.0  # far below any stand test (10-20 s); less is a fragment of one
MAX_SAMPLES = 600_000
MIN_SAMPLE_RATE_HZ = 500.0  # below: rejected (format spec)
NOMINAL_SAMPLE_RATE_HZ = 1000.0  # below: warning (EGEA minimum for phase measurement)
# Time stamps are written to 1 us, so a 1 kHz file's rate computes as 999.9... Hz.
SAMPLE_RATE_RTOL = 1e-3
# Every sampling interval must lie within +/-10 % of the median interval: that passes
# time-stamp rounding and clock jitter but rejects dropped samples (a 100 % gap), whose
# phase error at 25 Hz would be 9 degrees per lost millisecond.
MAX_INTERVAL_DEVIATION = 0.10
# Percentiles for "peak-to-peak": a few noise spikes (up to 0.5 % of the samples) must
# not decide; a sine's 0.5 % percentile is within 0.02 % of its peak.
ROBUST_PERCENTILES = (0.5, 99.5)
# The laser's range is +/-0.01 m, so more than 0.05 m peak-to-peak cannot be metres.
MAX_DISPLACEMENT_P2P_M = 0.05
AMPLITUDE_NOMINAL_M = 0.003
AMPLITUDE_TOLERANCE_M = 0.0003
SWEEP_HIGH_HZ = 18.0
SWEEP_LOW_HZ = 4.0
# A cycle's frequency is its average over the cycle: a run-down that just reaches the
# bound measures a little inside it.
SWEEP_TOLERANCE = 0.02
CLIP_MIN_RUN = 20  # consecutive samples equal to the channel's extreme
REST_MIN_S = 0.5
# "Still": within 0.1 mm of the starting position (sensor noise sigma is 3.3 um, the
# excitation 3 mm).
REST_BAND_M = 1e-4
STATIC_LOAD_MIN_N = 1000.0  # 100 daN
STATIC_LOAD_MAX_N = 11000.0  # 1100 daN
# A stand plate's moving mass: outside 5-40 kg it is a wrong value or unit (the reference
# stand's is 14.5 kg). 0 only from the engine: a simulated sensor that sees no plate.
PLATE_MASS_RANGE_KG = (5.0, 40.0)
PLATE_MASS_MAX_KG = 200.0  # beyond: not a mass in kg at all (bad_metadata_value)
# force_delay_s beyond 20 ms (a third of a cycle at the 18 Hz top of the band) is a wrong
# unit or a fault, not a channel delay.
MAX_FORCE_DELAY_S = 0.02
MAX_FOUND_CHARS = 80
# A recording is one object holding meta and channels (3 objects, 3 to 6 arrays): limits
# far above that refuse a crafted document before json.loads builds it (an empty object
# costs about 160 bytes of memory per byte of JSON).
MAX_JSON_CONTAINERS = 64
MAX_JSON_DEPTH = 8
# Every metadata key and value, and the format's own keys.
MAX_JSON_STRINGS = 2 * MAX_META_LINES + 64

ERROR_CODES: dict[str, str] = {
    "empty_file": "the file (after decompression) is empty or only whitespace",
    "not_text": "not UTF-8 text, or contains binary control characters",
    "decompression_failed": "gzip magic bytes but the stream is corrupt or truncated",
    "too_large": "the data (after decompression) exceed max_bytes or the gzip-bomb limit",
    "bad_format_line": "first line is not `# format: stand-recording/1` (JSON: `format`)",
    "bad_json": "JSON syntax error",
    "json_too_complex": "more JSON objects, arrays or strings, or deeper nesting, than a recording",
    "number_too_long": "a JSON integer of more than 4300 digits (no float64 has that many)",
    "bad_structure": "JSON document does not have the format's shape",
    "bad_metadata": "a `#` line before the header is not `key: value`, or too many",
    "duplicate_metadata": "a metadata key appears twice",
    "missing_metadata": "`wheel` or `plate_mass_kg` is missing",
    "bad_metadata_value": "a known metadata key has a malformed or out-of-range value",
    "missing_column": "a required column (or the header line) is missing",
    "unknown_column": "a column name the format does not define (units are SI)",
    "duplicate_column": "a column appears twice",
    "ragged_row": "a CSV row has a different number of fields than the header",
    "channel_length_mismatch": "JSON channel arrays differ in length",
    "non_numeric": "a sample is not a decimal number",
    "non_finite": "a sample is NaN or infinite",
    "time_not_increasing": "time_s does not strictly increase",
    "sample_rate_too_low": "sample rate below 500 Hz",
    "non_uniform_sampling": "a sampling interval deviates more than 10 % from the median",
    "too_short": "too few samples, or the run-down does not cover 18 Hz down to 4 Hz",
    "too_long": "longer than 120 s or more than 600,000 samples",
    "displacement_in_mm": "a displacement channel's values look like millimetres",
    "amplitude_out_of_range": "excitation amplitude outside 3 mm +/- 0.3 mm",
    "plate_mass_implausible": "plate_mass_kg outside the 5-40 kg of a stand plate",
    "force_delay_implausible": "force_delay_s beyond 20 ms",
    "force_clipped": "plate_force_N sits at its extreme for many consecutive samples",
    "no_rest_period": "no static_force_N and no >= 0.5 s still period at the start",
    "static_load_out_of_range": "static wheel load outside 100..1100 daN",
}
WARNING_CODES: dict[str, str] = {
    "low_sample_rate": "sample rate 500 Hz to 1 kHz: accepted, phase less precise",
}

_FLOAT_KEYS = {
    "plate_mass_kg": "plate_mass_kg",
    "static_force_N": "static_force_n",
    "excitation_amplitude_m": "excitation_amplitude_m",
    "force_delay_s": "force_delay_s",
    "tyre_pressure_bar": "tyre_pressure_bar",
}
_TEXT_KEYS = ("stand_id", "recorded_at", "vehicle_vin", "operator")
_DISPLACEMENT_COLUMNS = ("plate_displacement_m", "plate_lateral_displacement_m")
# Column names without their unit suffix: a known stem with another suffix is a unit slip.
_COLUMN_STEMS = {
    "time": "time_s",
    "plate_displacement": "plate_displacement_m",
    "plate_force": "plate_force_N",
    "plate_acceleration": "plate_acceleration_m_s2",
    "lateral_force": "lateral_force_N",
    "plate_lateral_displacement": "plate_lateral_displacement_m",
}

_DECIMAL = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_META_LINE = re.compile(r"#\s*([A-Za-z][A-Za-z0-9_.\-]*)\s*:(.*)")
_META_KEY = re.compile(r"[A-Za-z][A-Za-z0-9_.\-]*")
# Tab, LF and CR are text; any other C0 control character (or DEL) means binary data.
_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")
_NON_FINITE = re.compile(r"\s*[+-]?(nan|inf|infinity)\s*", re.IGNORECASE)
_TEXT_BYTES = bytes(c for c in range(256) if c in (9, 10, 13) or 32 <= c != 127)
_GZIP_MAGIC = b"\x1f\x8b"
_BOM = b"\xef\xbb\xbf"


# --- results ------------------------------------------------------------------------


@dataclass(frozen=True)
class RecordingIssue:
    """A finding that does not reject the recording (a warning for the operator)."""

    code: str
    message: str


class RecordingError(CodedError, ValueError):
    """A rejected recording: which rule (code), where (line or JSON path) and what was found."""

    def __init__(
        self,
        code: str,
        message: str,
        *,
        line: int | None = None,
        column: str | None = None,
        found: str | None = None,
    ) -> None:
        super().__init__(
            code, message, line=line, column=column, found=None if found is None else _clip(found)
        )

    @property
    def line(self) -> int | None:
        """The line (CSV) where the rule was broken."""
        return self.details["line"]

    @property
    def column(self) -> str | None:
        """The column (CSV) or JSON path where the rule was broken."""
        return self.details["column"]

    @property
    def found(self) -> str | None:
        """What was found there, clipped."""
        return self.details["found"]

    def __repr__(self) -> str:
        return f"RecordingError({self.code!r}, {self.message!r}, line={self.line!r})"


def _clip(text: str) -> str:
    """Shorten a found text so an error never carries a whole file."""
    return text if len(text) <= MAX_FOUND_CHARS else text[: MAX_FOUND_CHARS - 3] + "..."


# --- public API ---------------------------------------------------------------------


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
            f"the file has {len(raw)} bytes, more than the limit of {max_bytes}",
            found=f"{len(raw)} bytes",
        )
    if raw[:2] == _GZIP_MAGIC:
        limit = DEFAULT_MAX_DECOMPRESSED_BYTES if max_bytes is None else max_bytes
        raw = _gunzip(raw, limit)
    if raw.startswith(_BOM):
        raw = raw[len(_BOM) :]
    if not raw.strip():
        raise RecordingError("empty_file", "the file is empty")
    _check_text(raw)
    start = raw.lstrip()[:1]
    name = (filename or "").lower().removesuffix(".gz")
    if start in (b"{", b"[") or (name.endswith(".json") and start != b"#"):
        meta, channels, where = _parse_json(raw, self_test)
    else:
        meta, channels, where = _parse_csv(raw, self_test)
    issues = _validate_signals(meta, channels, where, self_test)
    return Recording(meta=meta, channels=channels), issues


def read_recording_file(
    path: str | Path, self_test: bool = False
) -> tuple[Recording, list[RecordingIssue]]:
    """Read and validate a recording file from disk (see `read_recording`)."""
    p = Path(path)
    return read_recording(p.read_bytes(), filename=p.name, self_test=self_test)


# --- bytes to text ------------------------------------------------------------------


def _gunzip(data: bytes, limit: int) -> bytes:
    """Decompress all gzip members, stopping as soon as the output would exceed `limit`."""
    out: list[bytes] = []
    total = 0
    rest = data
    while rest:
        d = zlib.decompressobj(wbits=16 + zlib.MAX_WBITS)
        try:
            # Output capped at limit + 1: reaching it proves the data are too large
            # without ever holding more than that in memory.
            chunk = d.decompress(rest, limit + 1 - total)
        except zlib.error as exc:
            raise RecordingError(
                "decompression_failed", f"the gzip data are corrupt: {exc}"
            ) from None
        total += len(chunk)
        if total > limit:
            raise RecordingError(
                "too_large",
                f"the decompressed data exceed the limit of {limit} bytes",
                found=f"> {limit} bytes",
            )
        out.append(chunk)
        if not d.eof:
            raise RecordingError(
                "decompression_failed", "the gzip data are truncated (the stream does not end)"
            )
        rest = d.unused_data
        if rest.strip(b"\x00") == b"":  # zero padding after the last member is legal
            break
        if rest[:2] != _GZIP_MAGIC:
            raise RecordingError(
                "decompression_failed", "unexpected bytes after the end of the gzip data"
            )
    return b"".join(out)


def _check_text(raw: bytes) -> None:
    """Reject bytes that are not UTF-8 text, naming the line of the first offending byte."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        hint = " (it looks like UTF-16)" if raw[:2] in (b"\xff\xfe", b"\xfe\xff") else ""
        line = raw.count(b"\n", 0, exc.start) + 1
        raise RecordingError(
            "not_text",
            f"line {line}: the file is not UTF-8 text{hint}",
            line=line,
            found=raw[exc.start : exc.start + 8].hex(" "),
        ) from None
    # bytes.translate deleting every text byte is ~10x faster than a regex search;
    # the regex then only runs to locate an offending byte.
    m = _CONTROL.search(text) if raw.translate(None, _TEXT_BYTES) else None
    if m is not None:
        line = text.count("\n", 0, m.start()) + 1
        raise RecordingError(
            "not_text",
            f"line {line}: binary data (control character {m.group()!r}), not a text recording",
            line=line,
            found=repr(m.group()),
        )


# --- where a sample lives (for messages) ----------------------------------------------


class _CsvWhere:
    """Locates samples of a parsed CSV: physical line numbers and the field's text."""

    def __init__(self, block: bytes, first_line: int, columns: list[str]) -> None:
        self.block = block
        self.first_line = first_line
        self.columns = columns

    def line(self, index: int) -> int:
        """1-based physical line of sample `index`."""
        return self.first_line + index

    def label(self, column: str, index: int) -> str:
        """The column as named in error reports."""
        return column

    def text(self, column: str, index: int) -> str:
        """The sample's text as written (error path only: splits the block)."""
        row = self.block.split(b"\n", index + 1)[index]
        fields = row.rstrip(b"\r").split(b",")
        return fields[self.columns.index(column)].strip().decode("utf-8", "replace")

    def at(self, column: str, index: int) -> str:
        """'line N, column C' for messages."""
        return f"line {self.line(index)}, column {column}"


class _JsonWhere:
    """Locates samples of a parsed JSON document by JSON path."""

    def __init__(self, channels: dict[str, list[Any]]) -> None:
        self.channels = channels

    def line(self, index: int) -> int | None:
        """JSON samples have no meaningful line (the writer emits one line)."""
        return None

    def label(self, column: str, index: int) -> str:
        """JSON path of the sample."""
        return f"channels.{column}[{index}]"

    def text(self, column: str, index: int) -> str:
        """The sample's JSON text."""
        return json.dumps(self.channels[column][index])

    def at(self, column: str, index: int) -> str:
        """The JSON path for messages."""
        return self.label(column, index)


_Where = _CsvWhere | _JsonWhere


def _sample_error(
    code: str, where: _Where, column: str, index: int, message: str, found: str | None = None
) -> RecordingError:
    """A RecordingError located at one sample (line/column for CSV, path for JSON)."""
    return RecordingError(
        code,
        f"{where.at(column, index)}: {message}",
        line=where.line(index),
        column=where.label(column, index),
        found=where.text(column, index) if found is None else found,
    )


# --- metadata -----------------------------------------------------------------------


@dataclass(frozen=True)
class _MetaEntry:
    """One metadata value as found, with where it was found."""

    value: Any  # str from CSV, any JSON value from JSON
    line: int | None
    column: str | None
    is_json: bool

    def at(self, key: str) -> str:
        """'line N' or the JSON path, for messages."""
        return f"line {self.line}" if self.line is not None else str(self.column)


def _meta_error(code: str, key: str, entry: _MetaEntry, message: str) -> RecordingError:
    """A RecordingError located at a metadata entry."""
    found = entry.value if isinstance(entry.value, str) else json.dumps(entry.value)
    return RecordingError(
        code, f"{entry.at(key)}: {message}", line=entry.line, column=entry.column, found=found
    )


def _meta_float(key: str, entry: _MetaEntry) -> float:
    """A numeric metadata value: a JSON number, or a plain decimal in CSV."""
    v = entry.value
    if entry.is_json:
        ok = isinstance(v, int | float) and not isinstance(v, bool)
        x = float(v) if ok else float("nan")
    else:
        ok = _DECIMAL.fullmatch(v) is not None
        x = float(v) if ok else float("nan")
    if not ok or not np.isfinite(x):
        raise _meta_error("bad_metadata_value", key, entry, f"{key} must be a decimal number")
    return x


def _meta_text(key: str, entry: _MetaEntry) -> str:
    """A text metadata value (JSON strings only)."""
    if entry.is_json and not isinstance(entry.value, str):
        raise _meta_error("bad_metadata_value", key, entry, f"{key} must be a string")
    return str(entry.value)


def _check_range(
    key: str,
    entry: _MetaEntry,
    x: float,
    lo: float,
    hi: float,
    unit: str,
    include_lo: bool = False,
) -> None:
    """Reject a numeric metadata value outside (lo, hi] (or [lo, hi] with `include_lo`)."""
    if not (lo <= x if include_lo else lo < x) or x > hi:
        opening = "[" if include_lo else "("
        raise _meta_error(
            "bad_metadata_value",
            key,
            entry,
            f"{key} = {x:g} is outside the plausible range {opening}{lo:g}, {hi:g}] {unit}",
        )


def _build_meta(entries: dict[str, _MetaEntry], is_json: bool, self_test: bool) -> RecordingMeta:
    """Parse known metadata keys into RecordingMeta; unknown keys go to `extra` as text."""
    fields: dict[str, Any] = {}
    extra: dict[str, str] = {}
    for key, entry in entries.items():
        if entry.value is None:  # JSON null: the key is absent
            continue
        if key in _FLOAT_KEYS:
            x = _meta_float(key, entry)
            if key == "plate_mass_kg":
                _check_range(key, entry, x, 0.0, PLATE_MASS_MAX_KG, "kg", include_lo=True)
            elif key == "excitation_amplitude_m":
                _check_range(key, entry, x, 0.0, MAX_DISPLACEMENT_P2P_M, "m (SI: metres)")
            elif key == "force_delay_s" and abs(x) > MAX_FORCE_DELAY_S:
                raise _meta_error(
                    "force_delay_implausible",
                    key,
                    entry,
                    f"force_delay_s = {x:g} s is beyond the plausible "
                    f"{MAX_FORCE_DELAY_S * 1e3:g} ms: a wrong unit (seconds expected) or a "
                    "stand fault - run the stand self-test",
                )
            elif key == "tyre_pressure_bar":
                _check_range(key, entry, x, 0.0, 10.0, "bar")
            fields[_FLOAT_KEYS[key]] = x
        elif key == "wheel":
            v = _meta_text(key, entry)
            if v not in WHEELS:
                raise _meta_error(
                    "bad_metadata_value", key, entry, f"wheel must be one of {', '.join(WHEELS)}"
                )
            fields["wheel"] = v
        elif key == "mode":
            v = _meta_text(key, entry)
            if v not in MODES:
                raise _meta_error(
                    "bad_metadata_value", key, entry, f"mode must be one of {', '.join(MODES)}"
                )
            fields["mode"] = v
        elif key == "simulated":
            v = entry.value
            ok = isinstance(v, bool) if entry.is_json else v in ("true", "false")
            if not ok:
                raise _meta_error(
                    "bad_metadata_value", key, entry, "simulated must be true or false"
                )
            fields["simulated"] = v is True or v == "true"
        elif key in _TEXT_KEYS:
            v = _meta_text(key, entry)
            if key == "recorded_at":
                try:
                    datetime.fromisoformat(v)
                except ValueError:
                    raise _meta_error(
                        "bad_metadata_value",
                        key,
                        entry,
                        "recorded_at must be an ISO 8601 time, e.g. 2026-12-12T10:15:00Z",
                    ) from None
            fields[key] = v
        else:
            v = entry.value
            if isinstance(v, dict | list):
                raise _meta_error(
                    "bad_metadata_value", key, entry, f"{key}: metadata values must be scalars"
                )
            extra[key] = v if isinstance(v, str) else json.dumps(v)
    for key in () if self_test else ("wheel", "plate_mass_kg"):
        if _FLOAT_KEYS.get(key, key) not in fields:
            near = [k for k in entries if k.lower() == key.lower() and k != key]
            hint = f" (found {near[0]!r}: key names are case-sensitive)" if near else ""
            raise RecordingError(
                "missing_metadata",
                f"the required metadata key {key} is missing{hint}",
                column=f"meta.{key}" if is_json else None,
            )
    m3 = fields.get("plate_mass_kg")
    simulated_without_plate = m3 == 0.0 and fields.get("simulated") is True
    if m3 is not None and not simulated_without_plate:
        lo, hi = PLATE_MASS_RANGE_KG
        if not lo <= m3 <= hi:
            raise _meta_error(
                "plate_mass_implausible",
                "plate_mass_kg",
                entries["plate_mass_kg"],
                f"plate_mass_kg = {m3:g} kg is outside the {lo:g}-{hi:g} kg of a stand "
                "plate's moving mass: a wrong value or unit - run the stand self-test",
            )
    return RecordingMeta(
        wheel=fields.pop("wheel", None),
        plate_mass_kg=fields.pop("plate_mass_kg", None),
        extra=extra,
        **fields,
    )


# --- columns ------------------------------------------------------------------------


def _unknown_column_message(name: str) -> str:
    """Explain an unknown column; a known quantity in another unit is called a unit slip."""
    accepted = ", ".join(ALL_COLUMNS)
    if name == "":
        return f"empty column name (a stray comma?); accepted columns: {accepted}"
    if ";" in name or "\t" in name:
        return f"column header {name!r}: the separator must be ',' ; accepted columns: {accepted}"
    low = name.lower()
    for stem, proper in _COLUMN_STEMS.items():
        if low == stem or low.startswith(stem + "_"):
            if low == proper.lower():
                return f"column {name!r}: names are case-sensitive, use {proper!r}"
            return (
                f"column {name!r} looks like a unit mistake: columns are in SI units, "
                f"use {proper!r} (accepted columns: {accepted})"
            )
    return f"unknown column {name!r}; accepted columns: {accepted}"


def _check_columns(names: list[str], mode: str, line: int | None, json_path: bool) -> None:
    """Reject unknown, duplicate or missing columns (lateral mode needs the lateral one)."""
    seen: set[str] = set()
    for name in names:
        col = f"channels.{name}" if json_path else name
        if name in seen:
            raise RecordingError(
                "duplicate_column", f"column {name!r} appears twice", line=line, column=col
            )
        seen.add(name)
        if name not in ALL_COLUMNS:
            raise RecordingError(
                "unknown_column", _unknown_column_message(name), line=line, column=col, found=name
            )
    required = list(REQUIRED_COLUMNS)
    if mode == "lateral":
        required.append("plate_lateral_displacement_m")
    for name in required:
        if name not in seen:
            why = " (mode lateral: it carries the excitation)" if name in OPTIONAL_COLUMNS else ""
            raise RecordingError(
                "missing_column",
                f"the required column {name} is missing{why}",
                line=line,
                column=f"channels.{name}" if json_path else name,
            )


# --- CSV ----------------------------------------------------------------------------

_POW10 = np.array([10.0**i for i in range(23)])


@nb.njit(cache=True, nogil=True)
def _count_newlines(buf: NDArray[np.uint8]) -> int:
    """Number of LF bytes (a compiled loop: bytes.count is ~6x slower here)."""
    k = 0
    for i in range(buf.shape[0]):
        k += buf[i] == 10
    return k


@nb.njit(cache=True, nogil=True)
def _parse_block(buf: NDArray[np.uint8], n_cols: int, n_rows: int, pow10: NDArray) -> tuple:
    """Parse comma-separated decimal rows into a (n_cols, n_rows) array in one pass.

    Decimals with at most 2^53 as mantissa and |exponent| <= 22 are converted exactly
    (Clinger's fast path: one correctly rounded operation on exact operands), so the
    result equals Python's float(); other fields are returned as (start, end) spans for
    float() in Python. Stops at the first bad field or row with a status code.
    """
    n = buf.shape[0]
    out = np.empty((n_cols, n_rows))
    slow = np.empty((3, 64), np.int64)
    n_slow = 0
    row = 0
    col = 0
    i = 0
    while True:
        start = i
        while i < n and (buf[i] == 32 or buf[i] == 9):
            i += 1
        neg = False
        if i < n and (buf[i] == 43 or buf[i] == 45):
            neg = buf[i] == 45
            i += 1
        mant = 0
        e10 = 0
        digits = 0
        exact = True
        while i < n and 48 <= buf[i] <= 57:
            if mant < 100_000_000_000_000_000:
                mant = mant * 10 + (buf[i] - 48)
            else:
                e10 += 1
                exact = False
            digits += 1
            i += 1
        if i < n and buf[i] == 46:
            i += 1
            while i < n and 48 <= buf[i] <= 57:
                if mant < 100_000_000_000_000_000:
                    mant = mant * 10 + (buf[i] - 48)
                    e10 -= 1
                else:
                    exact = False
                digits += 1
                i += 1
        if digits == 0:
            return out, slow, n_slow, 1, row, col, start
        if i < n and (buf[i] == 101 or buf[i] == 69):
            i += 1
            eneg = False
            if i < n and (buf[i] == 43 or buf[i] == 45):
                eneg = buf[i] == 45
                i += 1
            ev = 0
            edigits = 0
            while i < n and 48 <= buf[i] <= 57:
                if ev < 100_000:
                    ev = ev * 10 + (buf[i] - 48)
                edigits += 1
                i += 1
            if edigits == 0:
                return out, slow, n_slow, 1, row, col, start
            e10 += -ev if eneg else ev
        while i < n and (buf[i] == 32 or buf[i] == 9):
            i += 1
        if i < n and buf[i] == 13 and (i + 1 == n or buf[i + 1] == 10):
            i += 1
        if i < n and buf[i] != 44 and buf[i] != 10:
            return out, slow, n_slow, 1, row, col, start
        if exact and mant <= 9_007_199_254_740_992 and -22 <= e10 <= 22:
            v = mant * pow10[e10] if e10 >= 0 else mant / pow10[-e10]
            out[col, row] = -v if neg else v
        else:
            if n_slow == slow.shape[1]:
                grown = np.empty((3, 2 * n_slow), np.int64)
                grown[:, :n_slow] = slow
                slow = grown
            slow[0, n_slow] = col * n_rows + row
            slow[1, n_slow] = start
            slow[2, n_slow] = i
            n_slow += 1
        if i >= n or buf[i] == 10:
            if col != n_cols - 1:
                return out, slow, n_slow, 3, row, col, start
            row += 1
            col = 0
            i += 1
            if i >= n:
                return out, slow, n_slow, 0, row, col, i
            if row == n_rows:  # more lines than counted cannot happen; guard anyway
                return out, slow, n_slow, 2, row, col, i
        else:
            col += 1
            if col >= n_cols:
                return out, slow, n_slow, 2, row, col, start
            i += 1


def _parse_csv(
    raw: bytes, self_test: bool
) -> tuple[RecordingMeta, dict[str, NDArray[np.float64]], _Where]:
    """Parse CSV bytes: format line, metadata, header, then the data block in one pass."""
    pos = 0
    line_no = 0
    entries: dict[str, _MetaEntry] = {}
    header: str | None = None
    while pos < len(raw):
        end = raw.find(b"\n", pos)
        end = len(raw) if end < 0 else end
        line_no += 1
        line = raw[pos:end].decode("utf-8").removesuffix("\r")
        pos = end + 1
        if line_no == 1:
            _check_format_line(line)
            entries["format"] = _MetaEntry(FORMAT_ID, 1, None, False)
            continue
        if line.startswith("#"):
            if len(entries) >= MAX_META_LINES:
                raise RecordingError(
                    "bad_metadata",
                    f"line {line_no}: more than {MAX_META_LINES} metadata lines",
                    line=line_no,
                )
            m = _META_LINE.fullmatch(line.strip())
            if m is None or not m.group(2).strip():
                raise RecordingError(
                    "bad_metadata",
                    f"line {line_no}: metadata lines must read '# key: value'",
                    line=line_no,
                    found=line,
                )
            key, value = m.group(1), m.group(2).strip()
            if key in entries:
                raise RecordingError(
                    "duplicate_metadata",
                    f"line {line_no}: metadata key {key} appears twice "
                    f"(first on line {entries[key].line})",
                    line=line_no,
                    found=line,
                )
            entries[key] = _MetaEntry(value, line_no, None, False)
            continue
        if not line.strip():
            continue  # blank lines between metadata and header carry nothing
        header = line
        break
    del entries["format"]
    meta = _build_meta(entries, is_json=False, self_test=self_test)
    if header is None:
        raise RecordingError(
            "missing_column", "the file has no column header line after the metadata"
        )
    names = [s.strip() for s in header.split(",")]
    _check_columns(names, meta.mode, line_no, json_path=False)
    header_line = line_no
    block = raw[pos:].rstrip(b" \t\r\n")
    if not block:
        raise RecordingError("too_short", "the file has a header but no data rows")
    buf = np.frombuffer(block, dtype=np.uint8)
    n_rows = _count_newlines(buf) + 1
    if n_rows > MAX_SAMPLES:
        raise RecordingError(
            "too_long",
            f"{n_rows} samples: a recording has at most {MAX_SAMPLES}",
            found=f"{n_rows} rows",
        )
    out, slow, n_slow, status, row, col, err_pos = _parse_block(buf, len(names), n_rows, _POW10)
    where = _CsvWhere(block, header_line + 1, names)
    if status != 0:
        raise _csv_row_error(block, header_line + 1, names, int(row), int(col), int(err_pos))
    if row != n_rows:  # cannot happen (the kernel reads every counted line); never silently
        raise RecordingError("ragged_row", "the data rows could not be counted consistently")
    flat = out.reshape(-1)
    for j in range(int(n_slow)):
        flat[slow[0, j]] = float(block[slow[1, j] : slow[2, j]])
    channels = {c: out[names.index(c)] for c in ALL_COLUMNS if c in names}
    return meta, channels, where


def _check_format_line(line: str) -> None:
    """The first line must be '# format: stand-recording/1'."""
    m = _META_LINE.fullmatch(line.strip())
    if m is not None and m.group(1) == "format" and m.group(2).strip() == FORMAT_ID:
        return
    if m is not None and m.group(1) == "format":
        why = f"unsupported format {m.group(2).strip()!r}; this reader reads {FORMAT_ID}"
    elif "time_s" in line:
        why = f"the file starts with the column header; add '# format: {FORMAT_ID}' first"
    else:
        why = f"the first line must be '# format: {FORMAT_ID}'"
    raise RecordingError("bad_format_line", f"line 1: {why}", line=1, found=line)


def _csv_row_error(
    block: bytes, first_line: int, names: list[str], row: int, col: int, pos: int
) -> RecordingError:
    """Explain the first bad row or field the parser stopped at (error path only)."""
    line_start = block.rfind(b"\n", 0, pos) + 1
    line_end = block.find(b"\n", pos)
    text = block[line_start : len(block) if line_end < 0 else line_end].decode("utf-8")
    text = text.removesuffix("\r")
    line = first_line + row
    fields = text.split(",")
    if text.lstrip().startswith("#"):
        return RecordingError(
            "bad_metadata",
            f"line {line}: metadata lines must come before the column header",
            line=line,
            found=text,
        )
    if not text.strip():
        return RecordingError(
            "ragged_row", f"line {line}: empty line inside the data", line=line, found=text
        )
    if len(fields) != len(names):
        hint = " (decimal comma? the decimal point is '.')" if len(fields) > len(names) else ""
        return RecordingError(
            "ragged_row",
            f"line {line}: {len(fields)} fields, but the header has {len(names)}{hint}",
            line=line,
            found=text,
        )
    field = fields[col].strip()
    if _NON_FINITE.fullmatch(field):
        return RecordingError(
            "non_finite",
            f"line {line}, column {names[col]}: {field!r} is not a finite number",
            line=line,
            column=names[col],
            found=field,
        )
    return RecordingError(
        "non_numeric",
        f"line {line}, column {names[col]}: {field!r} is not a decimal number",
        line=line,
        column=names[col],
        found=field,
    )


# --- JSON ---------------------------------------------------------------------------


class _JsonObject(dict[str, Any]):
    """A JSON object that remembers keys given twice (json.loads would keep the last)."""

    duplicates: list[str]


def _object_hook(pairs: list[tuple[str, Any]]) -> _JsonObject:
    """Build a JSON object recording duplicate keys."""
    obj = _JsonObject()
    obj.duplicates = []
    for k, v in pairs:
        if k in obj:
            obj.duplicates.append(k)
        obj[k] = v
    return obj


_NOT_BRACKET = bytes(b for b in range(256) if b not in b"[]{}")


def _check_json_size(raw: bytes) -> None:
    """Refuse a document with more structure than a recording before it is materialised.

    A few passes of bytes methods (C speed, no per-byte Python): a crafted document costs
    about its own size in memory and milliseconds in time.
    """
    # Escaped backslashes first, then escaped quotes: every quote left opens or closes a
    # string, so the even pieces between quotes are what lies outside strings.
    text = raw.replace(b"\\\\", b"").replace(b'\\"', b"")
    strings = text.count(b'"') // 2
    if strings > MAX_JSON_STRINGS:
        raise RecordingError(
            "json_too_complex",
            f"the document has {strings} strings; a recording has at most {MAX_JSON_STRINGS}",
            found=f"{strings} strings",
        )
    outside = text.split(b'"')[0::2]
    opened = sum(p.count(b"{") + p.count(b"[") for p in outside)
    closed = sum(p.count(b"}") + p.count(b"]") for p in outside)
    if max(opened, closed) > MAX_JSON_CONTAINERS:
        raise RecordingError(
            "json_too_complex",
            f"the document has {max(opened, closed)} objects and arrays; a recording has "
            f"at most {MAX_JSON_CONTAINERS}",
            found=f"{max(opened, closed)} objects and arrays",
        )
    depth = deepest = 0
    for bracket in b"".join(p.translate(None, _NOT_BRACKET) for p in outside):
        depth += 1 if bracket in b"{[" else -1
        deepest = max(deepest, depth)
    if deepest > MAX_JSON_DEPTH:
        raise RecordingError(
            "json_too_complex",
            f"objects and arrays are nested {deepest} deep; a recording needs at most "
            f"{MAX_JSON_DEPTH}",
            found=f"depth {deepest}",
        )


def _parse_json(
    raw: bytes, self_test: bool
) -> tuple[RecordingMeta, dict[str, NDArray[np.float64]], _Where]:
    """Parse a JSON recording document and convert its channels to float arrays."""
    _check_json_size(raw)
    try:
        doc = json.loads(raw.decode("utf-8"), object_pairs_hook=_object_hook)
    except json.JSONDecodeError as exc:
        raise RecordingError(
            "bad_json",
            f"line {exc.lineno}: not valid JSON: {exc.msg} (column {exc.colno})",
            line=exc.lineno,
            found=exc.doc[max(0, exc.pos - 20) : exc.pos + 20],
        ) from None
    except ValueError as exc:
        # Python refuses to convert an integer literal of more than 4300 digits (the
        # conversion is quadratic); no float64 needs a tenth of that.
        raise RecordingError("number_too_long", f"not a recording: {exc}") from None
    except RecursionError:
        raise RecordingError("bad_json", "not valid JSON: nested too deeply") from None
    if not isinstance(doc, dict):
        raise RecordingError("bad_structure", "the JSON document must be an object")
    _no_duplicates(doc, "", "bad_structure")
    for key in doc:
        if key not in ("format", "meta", "channels"):
            raise RecordingError(
                "bad_structure",
                f"unknown top-level key {key!r}; a recording has format, meta and channels",
                column=key,
            )
    if doc.get("format") != FORMAT_ID:
        found = json.dumps(doc.get("format"))
        raise RecordingError(
            "bad_format_line",
            f'format: the document\'s "format" must be {FORMAT_ID!r}',
            column="format",
            found=found,
        )
    meta_doc = doc.get("meta", {})
    if not isinstance(meta_doc, dict):
        raise RecordingError("bad_structure", "meta must be an object", column="meta")
    _no_duplicates(meta_doc, "meta.", "duplicate_metadata")
    entries: dict[str, _MetaEntry] = {}
    for key, value in meta_doc.items():
        if not _META_KEY.fullmatch(key):
            raise RecordingError(
                "bad_metadata", f"meta: {key!r} is not a metadata key name", column=f"meta.{key}"
            )
        entries[key] = _MetaEntry(value, None, f"meta.{key}", True)
    meta = _build_meta(entries, is_json=True, self_test=self_test)
    chans = doc.get("channels")
    if not isinstance(chans, dict):
        raise RecordingError("bad_structure", "channels must be an object", column="channels")
    _no_duplicates(chans, "channels.", "duplicate_column")
    _check_columns(list(chans), meta.mode, None, json_path=True)
    for name, values in chans.items():
        if not isinstance(values, list):
            raise RecordingError(
                "bad_structure", f"channels.{name} must be an array", column=f"channels.{name}"
            )
    n = len(chans["time_s"])
    for name, values in chans.items():
        if len(values) != n:
            raise RecordingError(
                "channel_length_mismatch",
                f"channels.{name} has {len(values)} values, channels.time_s has {n}",
                column=f"channels.{name}",
                found=f"{len(values)} values",
            )
    if n > MAX_SAMPLES:
        raise RecordingError(
            "too_long",
            f"{n} samples: a recording has at most {MAX_SAMPLES}",
            found=f"{n} samples",
        )
    where = _JsonWhere(chans)
    channels = {c: _json_channel(c, chans[c], where) for c in ALL_COLUMNS if c in chans}
    return meta, channels, where


def _no_duplicates(obj: dict[str, Any], prefix: str, code: str) -> None:
    """Reject a JSON object that gave a key twice."""
    dups = getattr(obj, "duplicates", [])
    if dups:
        raise RecordingError(
            code, f"{prefix}{dups[0]}: the key appears twice", column=f"{prefix}{dups[0]}"
        )


def _json_channel(name: str, values: list[Any], where: _JsonWhere) -> NDArray[np.float64]:
    """A JSON array of numbers as float64; strings, booleans and null are rejected."""
    # numpy would silently convert "1.5", true and null; check the element types first.
    if set(map(type, values)) <= {float, int}:
        try:
            return np.array(values, dtype=np.float64)
        except OverflowError:
            pass  # an integer beyond float range: located below
    for i, v in enumerate(values):
        if isinstance(v, bool) or not isinstance(v, int | float):
            kind = {str: "a string (numbers must not be quoted)", bool: "a boolean"}
            what = "null" if v is None else kind.get(type(v), type(v).__name__)
            raise _sample_error("non_numeric", where, name, i, f"{what}, not a number")
        if isinstance(v, int) and abs(v) > 1.7e308:
            raise _sample_error("non_finite", where, name, i, "beyond the float range")
    raise AssertionError("unreachable: every element was a finite-range number")


# --- signal rules -------------------------------------------------------------------


def _validate_signals(
    meta: RecordingMeta, ch: dict[str, NDArray[np.float64]], where: _Where, self_test: bool
) -> list[RecordingIssue]:
    """Apply the format's rules on the sampled signals; return warnings, raise on a breach."""
    issues: list[RecordingIssue] = []
    t = ch["time_s"]
    n = t.shape[0]
    if n < 2:
        raise RecordingError("too_short", f"{n} sample(s): not a recording", found=f"{n}")
    for name, x in ch.items():
        bad = ~np.isfinite(x)
        if bad.any():
            i = int(np.argmax(bad))
            raise _sample_error("non_finite", where, name, i, "not a finite number")

    dt = np.diff(t)
    if (dt <= 0).any():
        i = int(np.argmax(dt <= 0)) + 1
        raise _sample_error(
            "time_not_increasing",
            where,
            "time_s",
            i,
            f"time {t[i]!r} s does not follow {t[i - 1]!r} s (time must strictly increase)",
        )
    step = float(np.median(dt))
    rate = 1.0 / step
    if rate < MIN_SAMPLE_RATE_HZ * (1 - SAMPLE_RATE_RTOL):
        raise RecordingError(
            "sample_rate_too_low",
            f"sample rate {rate:.1f} Hz: at least {MIN_SAMPLE_RATE_HZ:.0f} Hz is required "
            f"(1 kHz recommended)",
            column="time_s",
            found=f"{rate:.1f} Hz",
        )
    if rate < NOMINAL_SAMPLE_RATE_HZ * (1 - SAMPLE_RATE_RTOL):
        issues.append(
            RecordingIssue(
                "low_sample_rate",
                f"sample rate {rate:.1f} Hz is below the 1 kHz the EGEA specification asks "
                "for phase measurement; accepted, but the phase angle is less precise",
            )
        )
    off = np.abs(dt - step) > MAX_INTERVAL_DEVIATION * step
    if off.any():
        i = int(np.argmax(off)) + 1
        raise _sample_error(
            "non_uniform_sampling",
            where,
            "time_s",
            i,
            f"sampling interval {dt[i - 1] * 1e3:.4g} ms differs by more than "
            f"{MAX_INTERVAL_DEVIATION:.0%} from the median {step * 1e3:.4g} ms "
            "(dropped or repeated samples?)",
        )
    duration = float(t[-1] - t[0])
    if duration < MIN_DURATION_S:
        # Before the amplitude: a few samples have none worth reporting.
        raise RecordingError(
            "too_short",
            f"the recording lasts {duration:.2f} s ({n} samples): a stand test runs for about "
            f"10-20 s, from 25 Hz down through the resonances; at least {MIN_DURATION_S:g} s "
            "is needed",
            column="time_s",
            found=f"{duration:.2f} s",
        )
    if duration > MAX_DURATION_S:
        raise RecordingError(
            "too_long",
            f"the recording lasts {duration:.1f} s, at most {MAX_DURATION_S:.0f} s is allowed",
            column="time_s",
            found=f"{duration:.1f} s",
        )

    p2p: dict[str, tuple[float, float]] = {}
    for name in _DISPLACEMENT_COLUMNS:
        if name in ch:
            lo, hi = np.percentile(ch[name], ROBUST_PERCENTILES)
            p2p[name] = (float(lo), float(hi))
            if hi - lo > MAX_DISPLACEMENT_P2P_M:
                raise RecordingError(
                    "displacement_in_mm",
                    f"column {name}: peak-to-peak {hi - lo:.4g} looks like millimetres; "
                    f"displacements are in metres (3 mm = 0.003)",
                    column=name,
                    found=f"peak-to-peak {hi - lo:.4g}",
                )
    exc_name = "plate_lateral_displacement_m" if meta.mode == "lateral" else "plate_displacement_m"
    lo, hi = p2p[exc_name]
    amplitude = 0.5 * (hi - lo)
    # Inclusive, at the spec's precision (0.01 mm): 3.30 mm is within 3 mm +/- 0.3 mm.
    off_mm = round(abs(amplitude - AMPLITUDE_NOMINAL_M) * 1e3, 2)
    if meta.mode != "lateral" and off_mm > round(AMPLITUDE_TOLERANCE_M * 1e3, 2):
        raise RecordingError(
            "amplitude_out_of_range",
            f"excitation amplitude {amplitude * 1e3:.2f} mm (half peak-to-peak of "
            f"{exc_name}); the test requires {AMPLITUDE_NOMINAL_M * 1e3:g} mm "
            f"+/- {AMPLITUDE_TOLERANCE_M * 1e3:g} mm",
            column=exc_name,
            found=f"{amplitude * 1e3:.2f} mm",
        )
    _check_sweep(t, ch[exc_name], amplitude, exc_name)
    _check_clipping(ch["plate_force_N"], where)
    if self_test:
        static_reaction_n(meta, ch)  # still needs its rest period (or static_force_N)
    else:
        _check_static_load(meta, ch)
    return issues


def _check_sweep(t: NDArray[np.float64], x: NDArray[np.float64], amp: float, name: str) -> None:
    """The run-down (after the highest frequency) must reach >= 18 Hz and then <= 4 Hz."""
    edges = cycle_edges_s(t, x, amplitude=amp) if amp > 0 else np.empty(0)
    f = 1.0 / np.diff(edges) if edges.shape[0] > 1 else np.empty(0)
    if f.shape[0] == 0:
        raise RecordingError(
            "too_short",
            f"no excitation cycles found in {name}: the run-down must cover "
            f"{SWEEP_HIGH_HZ:g} Hz down to {SWEEP_LOW_HZ:g} Hz",
            column=name,
            found="0 cycles",
        )
    high = np.flatnonzero(f >= SWEEP_HIGH_HZ * (1 - SWEEP_TOLERANCE))
    if high.shape[0] == 0:
        raise RecordingError(
            "too_short",
            f"the excitation reaches only {f.max():.1f} Hz; the run-down must start at "
            f"{SWEEP_HIGH_HZ:g} Hz or above",
            column=name,
            found=f"max {f.max():.1f} Hz",
        )
    # Cycles after the last fast one are the run-down; the spin-up does not count.
    after = f[high[-1] + 1 :]
    if after.shape[0] == 0 or after.min() > SWEEP_LOW_HZ * (1 + SWEEP_TOLERANCE):
        lowest = f"{after.min():.1f} Hz" if after.shape[0] else f"{f[high[-1]]:.1f} Hz"
        raise RecordingError(
            "too_short",
            f"the run-down ends at {lowest}; it must continue down to {SWEEP_LOW_HZ:g} Hz",
            column=name,
            found=f"min {lowest}",
        )


def _longest_run(mask: NDArray[np.bool_]) -> tuple[int, int]:
    """(length, start index) of the longest run of True in `mask`."""
    padded = np.concatenate(([False], mask, [False])).astype(np.int8)
    d = np.diff(padded)
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    k = int(np.argmax(ends - starts))
    return int(ends[k] - starts[k]), int(starts[k])


def _check_clipping(force: NDArray[np.float64], where: _Where) -> None:
    """Reject a force channel that sits at its maximum or minimum: a saturated sensor."""
    for extreme, word in ((force.max(), "maximum"), (force.min(), "minimum")):
        mask = force == extreme
        if np.count_nonzero(mask) < CLIP_MIN_RUN:
            continue
        run, start = _longest_run(mask)
        if run >= CLIP_MIN_RUN:
            raise _sample_error(
                "force_clipped",
                where,
                "plate_force_N",
                start,
                f"the force stays at its {word} {extreme:g} N for {run} consecutive samples "
                "(sensor saturated or channel flat)",
                found=f"{extreme:g} N x {run}",
            )


def rest_end_index(channels: dict[str, NDArray[np.float64]]) -> int:
    """Index of the first sample at which any displacement channel leaves its start."""
    t = channels["time_s"]
    rest_end = t.shape[0]
    n_ref = max(1, int(np.searchsorted(t, t[0] + 0.05)))
    for name in _DISPLACEMENT_COLUMNS:
        if name in channels:
            x = channels[name]
            moving = np.abs(x - np.median(x[:n_ref])) > REST_BAND_M
            if moving.any():
                rest_end = min(rest_end, int(np.argmax(moving)))
    return rest_end


def static_reaction_n(
    meta: RecordingMeta, channels: dict[str, NDArray[np.float64]]
) -> tuple[float, str]:
    """N_stm from `static_force_N`, else the mean force of the rest period at the start.

    Returns the value, N, and its source: "metadata" or "rest_period".
    """
    if meta.static_force_n is not None:
        return float(meta.static_force_n), "metadata"
    t = channels["time_s"]
    rest_end = rest_end_index(channels)
    still_s = float(t[rest_end] - t[0]) if rest_end < t.shape[0] else float(t[-1] - t[0])
    if still_s < REST_MIN_S:
        raise RecordingError(
            "no_rest_period",
            f"no static_force_N and the plate is still for only {still_s:.2f} s at the "
            f"start; at least {REST_MIN_S:g} s are needed to measure the static load",
            column="plate_displacement_m",
            found=f"{still_s:.3f} s still",
        )
    return float(np.mean(channels["plate_force_N"][:rest_end])), "rest_period"


def _check_static_load(meta: RecordingMeta, ch: dict[str, NDArray[np.float64]]) -> None:
    """Static wheel load N_st = N_stm - m3 g must be plausible; N_stm from meta or rest."""
    assert meta.plate_mass_kg is not None  # required by _build_meta
    n_stm, source = static_reaction_n(meta, ch)
    what = "static_force_N" if source == "metadata" else "the rest-period mean of plate_force_N"
    n_st = n_stm - meta.plate_mass_kg * G
    if not STATIC_LOAD_MIN_N <= n_st <= STATIC_LOAD_MAX_N:
        raise RecordingError(
            "static_load_out_of_range",
            f"static wheel load {n_st / 10:.0f} daN ({what} {n_stm:.1f} N minus the plate's "
            f"weight) is outside {STATIC_LOAD_MIN_N / 10:.0f}..{STATIC_LOAD_MAX_N / 10:.0f} daN",
            column="static_force_N" if meta.static_force_n is not None else "plate_force_N",
            found=f"{n_st / 10:.1f} daN",
        )
