"""The channels' names: known, not twice, the required ones present."""

from __future__ import annotations

from backend.diagnostics.recording.errors import RecordingError
from backend.i18n import Msg
from models.recording import ALL_COLUMNS, OPTIONAL_COLUMNS, REQUIRED_COLUMNS

# Column names without their unit suffix: a known stem with another suffix is a unit slip.
_COLUMN_STEMS = {
    "time": "time_s",
    "plate_displacement": "plate_displacement_m",
    "plate_force": "plate_force_N",
    "plate_acceleration": "plate_acceleration_m_s2",
    "lateral_force": "lateral_force_N",
    "plate_lateral_displacement": "plate_lateral_displacement_m",
}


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


def check_columns(names: list[str], mode: str, line: int | None, json_path: bool) -> None:
    """Reject unknown, duplicate or missing columns (lateral mode needs the lateral one)."""
    seen: set[str] = set()
    for name in names:
        col = f"channels.{name}" if json_path else name
        if name in seen:
            raise RecordingError(
                "duplicate_column",
                Msg("column {name!r} appears twice", name=name),
                line=line,
                column=col,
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
            why = (
                Msg(" (mode lateral: it carries the excitation)")
                if name in OPTIONAL_COLUMNS
                else ""
            )
            raise RecordingError(
                "missing_column",
                Msg("the required column {name} is missing{why}", name=name, why=why),
                line=line,
                column=f"channels.{name}" if json_path else name,
            )
