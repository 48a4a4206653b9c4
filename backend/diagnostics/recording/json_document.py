"""The JSON recording document: its size refused before it is built, then its shape."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
from numpy.typing import NDArray

from backend.diagnostics.recording.columns import check_columns
from backend.diagnostics.recording.errors import RecordingError
from backend.diagnostics.recording.limits import (
    MAX_JSON_CONTAINERS,
    MAX_JSON_DEPTH,
    MAX_JSON_STRINGS,
    MAX_SAMPLES,
)
from backend.diagnostics.recording.locate import JsonWhere, sample_error
from backend.diagnostics.recording.metadata import META_KEY, MetaEntry, build_meta
from backend.i18n import Msg
from models.recording import ALL_COLUMNS, FORMAT_ID, RecordingMeta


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
            Msg(
                "the document has {strings} strings; a recording has at most {MAX_JSON_STRINGS}",
                strings=strings,
                MAX_JSON_STRINGS=MAX_JSON_STRINGS,
            ),
            found=f"{strings} strings",
        )
    outside = text.split(b'"')[0::2]
    opened = sum(p.count(b"{") + p.count(b"[") for p in outside)
    closed = sum(p.count(b"}") + p.count(b"]") for p in outside)
    if max(opened, closed) > MAX_JSON_CONTAINERS:
        raise RecordingError(
            "json_too_complex",
            Msg(
                "the document has {value} objects and arrays; a recording has at "
                "most {MAX_JSON_CONTAINERS}",
                value=max(opened, closed),
                MAX_JSON_CONTAINERS=MAX_JSON_CONTAINERS,
            ),
            found=f"{max(opened, closed)} objects and arrays",
        )
    depth = deepest = 0
    for bracket in b"".join(p.translate(None, _NOT_BRACKET) for p in outside):
        depth += 1 if bracket in b"{[" else -1
        deepest = max(deepest, depth)
    if deepest > MAX_JSON_DEPTH:
        raise RecordingError(
            "json_too_complex",
            Msg(
                "objects and arrays are nested {deepest} deep; a recording needs at "
                "most {MAX_JSON_DEPTH}",
                deepest=deepest,
                MAX_JSON_DEPTH=MAX_JSON_DEPTH,
            ),
            found=f"depth {deepest}",
        )


def parse_json(
    raw: bytes, self_test: bool
) -> tuple[RecordingMeta, dict[str, NDArray[np.float64]], JsonWhere]:
    """Parse a JSON recording document and convert its channels to float arrays."""
    _check_json_size(raw)
    try:
        doc = json.loads(raw.decode("utf-8"), object_pairs_hook=_object_hook)
    except json.JSONDecodeError as exc:
        raise RecordingError(
            "bad_json",
            Msg(
                "line {lineno}: not valid JSON: {msg} (column {colno})",
                lineno=exc.lineno,
                msg=exc.msg,
                colno=exc.colno,
            ),
            line=exc.lineno,
            found=exc.doc[max(0, exc.pos - 20) : exc.pos + 20],
        ) from None
    except ValueError as exc:
        # Python refuses to convert an integer literal of more than 4300 digits (the
        # conversion is quadratic); no float64 needs a tenth of that.
        raise RecordingError("number_too_long", Msg("not a recording: {exc}", exc=exc)) from None
    except RecursionError:
        raise RecordingError("bad_json", Msg("not valid JSON: nested too deeply")) from None
    if not isinstance(doc, dict):
        raise RecordingError("bad_structure", Msg("the JSON document must be an object"))
    _no_duplicates(doc, "", "bad_structure")
    for key in doc:
        if key not in ("format", "meta", "channels"):
            raise RecordingError(
                "bad_structure",
                Msg(
                    "unknown top-level key {key!r}; a recording has format, meta and channels",
                    key=key,
                ),
                column=key,
            )
    if doc.get("format") != FORMAT_ID:
        found = json.dumps(doc.get("format"))
        raise RecordingError(
            "bad_format_line",
            Msg('format: the document\'s "format" must be {FORMAT_ID!r}', FORMAT_ID=FORMAT_ID),
            column="format",
            found=found,
        )
    meta_doc = doc.get("meta", {})
    if not isinstance(meta_doc, dict):
        raise RecordingError("bad_structure", Msg("meta must be an object"), column="meta")
    _no_duplicates(meta_doc, "meta.", "duplicate_metadata")
    entries: dict[str, MetaEntry] = {}
    for key, value in meta_doc.items():
        if not META_KEY.fullmatch(key):
            raise RecordingError(
                "bad_metadata",
                Msg("meta: {key!r} is not a metadata key name", key=key),
                column=f"meta.{key}",
            )
        entries[key] = MetaEntry(value, None, f"meta.{key}", True)
    meta = build_meta(entries, is_json=True, self_test=self_test)
    chans = doc.get("channels")
    if not isinstance(chans, dict):
        raise RecordingError("bad_structure", Msg("channels must be an object"), column="channels")
    _no_duplicates(chans, "channels.", "duplicate_column")
    check_columns(list(chans), meta.mode, None, json_path=True)
    for name, values in chans.items():
        if not isinstance(values, list):
            raise RecordingError(
                "bad_structure",
                Msg("channels.{name} must be an array", name=name),
                column=f"channels.{name}",
            )
    n = len(chans["time_s"])
    for name, values in chans.items():
        if len(values) != n:
            raise RecordingError(
                "channel_length_mismatch",
                Msg(
                    "channels.{name} has {value} values, channels.time_s has {n}",
                    name=name,
                    value=len(values),
                    n=n,
                ),
                column=f"channels.{name}",
                found=f"{len(values)} values",
            )
    if n > MAX_SAMPLES:
        raise RecordingError(
            "too_long",
            Msg("{n} samples: a recording has at most {MAX_SAMPLES}", n=n, MAX_SAMPLES=MAX_SAMPLES),
            found=f"{n} samples",
        )
    where = JsonWhere(chans)
    channels = {c: _json_channel(c, chans[c], where) for c in ALL_COLUMNS if c in chans}
    return meta, channels, where


def _no_duplicates(obj: dict[str, Any], prefix: str, code: str) -> None:
    """Reject a JSON object that gave a key twice."""
    dups = getattr(obj, "duplicates", [])
    if dups:
        raise RecordingError(
            code,
            Msg("{prefix}{value}: the key appears twice", prefix=prefix, value=dups[0]),
            column=f"{prefix}{dups[0]}",
        )


def _json_channel(name: str, values: list[Any], where: JsonWhere) -> NDArray[np.float64]:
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
            raise sample_error(
                "non_numeric", where, name, i, Msg("{what}, not a number", what=what)
            )
        if isinstance(v, int) and abs(v) > 1.7e308:
            raise sample_error("non_finite", where, name, i, Msg("beyond the float range"))
    raise AssertionError("unreachable: every element was a finite-range number")
