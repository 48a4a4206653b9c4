"""The metadata block: validated by the one schema, `RecordingMeta`, then weighed physically.

The schema (models/recording.py) holds the keys, types and bounds; here its errors become
the reader's coded errors, located at the file's line or JSON path, and the rules that
need the physics or the file's purpose (required keys, a stand plate's mass, a channel
delay) are applied.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Any

from annotated_types import Ge, Gt, Le
from pydantic import TypeAdapter, ValidationError
from pydantic_core import ErrorDetails

from backend.diagnostics.recording.errors import RecordingError
from backend.diagnostics.recording.limits import MAX_FORCE_DELAY_S, PLATE_MASS_RANGE_KG
from backend.i18n import Msg
from models.recording import SOURCE, RecordingMeta, meta_key

META_LINE = re.compile(r"#\s*([A-Za-z][A-Za-z0-9_.\-]*)\s*:(.*)")
META_KEY = re.compile(r"[A-Za-z][A-Za-z0-9_.\-]*")

_SCHEMA: TypeAdapter[RecordingMeta] = TypeAdapter(RecordingMeta)
_FIELDS = RecordingMeta.__pydantic_fields__
_FIELD_OF_KEY = {meta_key(name): name for name in _FIELDS if name != "extra"}
_REQUIRED = ("wheel", "plate_mass_kg")  # except in a self-test run (no wheel on the plate)
# Pydantic's own number errors (a JSON number beyond float64, infinity) read as ours.
_NUMBER_ERRORS = frozenset({"finite_number", "float_type", "float_parsing"})


@dataclass(frozen=True)
class MetaEntry:
    """One metadata value as found, with where it was found."""

    value: Any  # str from CSV, any JSON value from JSON
    line: int | None
    column: str | None
    is_json: bool

    def at(self, key: str) -> Msg | str:
        """'line N' or the JSON path, for messages."""
        return Msg("line {line}", line=self.line) if self.line is not None else str(self.column)


def _meta_error(code: str, key: str, entry: MetaEntry, message: Msg | str) -> RecordingError:
    """A RecordingError located at a metadata entry."""
    found = entry.value if isinstance(entry.value, str) else json.dumps(entry.value)
    return RecordingError(
        code,
        Msg("{value}: {message}", value=entry.at(key), message=message),
        line=entry.line,
        column=entry.column,
        found=found,
    )


def _rule_broken(key: str, error: ErrorDetails) -> str:
    """What the schema's error says, in the reader's words."""
    if error["type"] == "metadata_value":
        return f"{key} {error['msg']}"
    if error["type"] in _NUMBER_ERRORS:
        return f"{key} must be a decimal number"
    if error["type"] in ("greater_than", "greater_than_equal", "less_than_equal"):
        info = _FIELDS[_FIELD_OF_KEY[key]]
        bounds = {type(m): m for m in info.metadata}
        closed = Ge in bounds
        lo = bounds[Ge].ge if closed else bounds[Gt].gt
        hi = bounds[Le].le
        extra = info.json_schema_extra
        unit = extra.get("unit", "") if isinstance(extra, dict) else ""
        opening = "[" if closed else "("
        return (
            f"{key} = {float(error['input']):g} is outside the plausible range "
            f"{opening}{lo:g}, {hi:g}] {unit}"
        )
    return f"{key}: {error['msg']}"


def schema_error(
    exc: ValidationError, entries: dict[str, MetaEntry] | None = None
) -> RecordingError:
    """The schema's first broken rule as the reader's error (`bad_metadata_value`).

    With the file's `entries`, the first in the file's order (as a reader meets them),
    located there; without (metadata a program built), located by its key.
    """
    errors = exc.errors()
    if entries is not None:
        order = list(entries)
        errors = sorted(errors, key=lambda e: order.index(str(e["loc"][0])))
    first = errors[0]
    key = str(first["loc"][0])
    entry = (entries or {}).get(key) or MetaEntry(first["input"], None, f"meta.{key}", True)
    return _meta_error("bad_metadata_value", key, entry, _rule_broken(key, first))


def build_meta(entries: dict[str, MetaEntry], is_json: bool, self_test: bool) -> RecordingMeta:
    """Validate the metadata entries into RecordingMeta; unknown keys go to `extra` as text."""
    known: dict[str, Any] = {}
    extra: dict[str, str] = {}
    for key, entry in entries.items():
        v = entry.value
        if v is None:  # JSON null: the key is absent
            continue
        if key in _FIELD_OF_KEY:
            known[key] = v
        elif isinstance(v, dict | list):
            raise _meta_error(
                "bad_metadata_value",
                key,
                entry,
                Msg("{key}: metadata values must be scalars", key=key),
            )
        else:
            extra[key] = v if isinstance(v, str) else json.dumps(v)
    try:
        meta = _SCHEMA.validate_python(
            {**known, "extra": extra}, context={SOURCE: "json" if is_json else "csv"}
        )
    except ValidationError as exc:
        raise schema_error(exc, entries) from None
    _check_physics(meta, entries, is_json, self_test)
    return meta


def _check_physics(
    meta: RecordingMeta, entries: dict[str, MetaEntry], is_json: bool, self_test: bool
) -> None:
    """Required keys, then the values a stand can have (channel delay, plate mass)."""
    if meta.force_delay_s is not None and abs(meta.force_delay_s) > MAX_FORCE_DELAY_S:
        raise _meta_error(
            "force_delay_implausible",
            "force_delay_s",
            entries["force_delay_s"],
            Msg(
                "force_delay_s = {force_delay_s:g} s is beyond the plausible "
                "{value:g} ms: a wrong unit (seconds expected) or a stand fault - "
                "run the stand self-test",
                force_delay_s=meta.force_delay_s,
                value=MAX_FORCE_DELAY_S * 1e3,
            ),
        )
    for key in () if self_test else _REQUIRED:
        if getattr(meta, _FIELD_OF_KEY[key]) is None:
            near = [k for k in entries if k.lower() == key.lower() and k != key]
            hint = (
                Msg(" (found {near!r}: key names are case-sensitive)", near=near[0]) if near else ""
            )
            raise RecordingError(
                "missing_metadata",
                Msg("the required metadata key {key} is missing{hint}", key=key, hint=hint),
                column=f"meta.{key}" if is_json else None,
            )
    m3 = meta.plate_mass_kg
    simulated_without_plate = m3 == 0.0 and meta.simulated
    if m3 is not None and not simulated_without_plate:
        lo, hi = PLATE_MASS_RANGE_KG
        if not lo <= m3 <= hi:
            raise _meta_error(
                "plate_mass_implausible",
                "plate_mass_kg",
                entries["plate_mass_kg"],
                Msg(
                    "plate_mass_kg = {m3:g} kg is outside the {lo:g}-{hi:g} kg of a "
                    "stand plate's moving mass: a wrong value or unit - run the stand "
                    "self-test",
                    m3=m3,
                    lo=lo,
                    hi=hi,
                ),
            )
