"""The column mapping of one stand model (a TOML file), checked when it is loaded."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

# Accelerometers in g are calibrated against standard gravity (ISO 80000-3), not local g.
STANDARD_GRAVITY_M_S2 = 9.80665

# SI factor of each unit a stand may export, per quantity.
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6}
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6}
FORCE_UNITS = {"N": 1.0, "daN": 10.0, "kN": 1e3}
ACCELERATION_UNITS = {
    "m/s^2": 1.0,
    "m/s2": 1.0,
    "m_s2": 1.0,
    "g": STANDARD_GRAVITY_M_S2,
    "mm/s^2": 1e-3,
}
MASS_UNITS = {"kg": 1.0}
PRESSURE_UNITS = {"bar": 1.0, "kPa": 1e-2}

# Target column of the recording format -> (the mapping's key, its units).
COLUMNS = {
    "time_s": ("time", TIME_UNITS),
    "plate_displacement_m": ("plate_displacement", LENGTH_UNITS),
    "plate_force_N": ("force", FORCE_UNITS),
    "plate_acceleration_m_s2": ("plate_acceleration", ACCELERATION_UNITS),
    "lateral_force_N": ("lateral_force", FORCE_UNITS),
    "plate_lateral_displacement_m": ("plate_lateral_displacement", LENGTH_UNITS),
}
REQUIRED_COLUMN_KEYS = ("time", "plate_displacement", "force")

# Metadata the mapping can fill: the mapping's key -> (the format's key, units if numeric).
META_KEYS: dict[str, tuple[str, dict[str, float] | None]] = {
    "vin": ("vehicle_vin", None),
    "wheel": ("wheel", None),
    "plate_mass_kg": ("plate_mass_kg", MASS_UNITS),
    "static_force_N": ("static_force_N", FORCE_UNITS),
    "force_delay_s": ("force_delay_s", TIME_UNITS),
    "excitation_amplitude_m": ("excitation_amplitude_m", LENGTH_UNITS),
    "tyre_pressure_bar": ("tyre_pressure_bar", PRESSURE_UNITS),
    "stand_id": ("stand_id", None),
    "recorded_at": ("recorded_at", None),
    "operator": ("operator", None),
    "mode": ("mode", None),
}
# What a self-test result (`shocklab stand-calibrate --json`) holds.
SELF_TEST_KEYS = ("plate_mass_kg", "force_delay_s")


class MappingError(ValueError):
    """A mapping file that cannot be used: which file and what is wrong, in plain words."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class CsvLayout(_Strict):
    """How the stand writes its CSV."""

    delimiter: str = Field(",", min_length=1, max_length=1)
    decimal: Literal[".", ","] = "."
    skip_lines: int = Field(0, ge=0, le=1000, description="lines before the column header")
    skip_after_header: int = Field(0, ge=0, le=10, description="e.g. a line of units")
    encoding: str = "utf-8-sig"
    header_separator: str = Field(":", min_length=1, description="of 'KEY: value' header lines")

    @model_validator(mode="after")
    def _distinct(self) -> CsvLayout:
        if self.delimiter == self.decimal:
            raise ValueError(f"delimiter and decimal are both {self.delimiter!r}")
        return self


class ColumnMap(_Strict):
    """One source column: its name, unit, sign and offset (in the source unit)."""

    name: str = Field(min_length=1)
    unit: str
    sign: Literal[1, -1] = 1
    offset: float = 0.0


class Columns(_Strict):
    """Which source column becomes which channel of the recording."""

    time: ColumnMap
    plate_displacement: ColumnMap
    force: ColumnMap
    plate_acceleration: ColumnMap | None = None
    lateral_force: ColumnMap | None = None
    plate_lateral_displacement: ColumnMap | None = None

    @model_validator(mode="after")
    def _units(self) -> Columns:
        for key, units in COLUMNS.values():
            col: ColumnMap | None = getattr(self, key)
            if col is not None and col.unit not in units:
                raise ValueError(
                    f"columns.{key}: unit {col.unit!r} is not one of {', '.join(units)}"
                )
        return self


class FromFilename(_Strict):
    """A value found in the export's file name by a regular expression (its first group)."""

    from_: Literal["filename"] = Field(alias="from")
    pattern: str
    unit: str | None = None

    @field_validator("pattern")
    @classmethod
    def _compiles(cls, v: str) -> str:
        try:
            rx = re.compile(v)
        except re.error as exc:
            raise ValueError(f"pattern {v!r} is not a regular expression: {exc}") from None
        if rx.groups < 1:
            raise ValueError(f"pattern {v!r} needs a group ( ) around the value")
        return v


class FromHeader(_Strict):
    """A value from a 'KEY: value' line of the export's header block."""

    from_: Literal["header"] = Field(alias="from")
    key: str = Field(min_length=1)
    unit: str | None = None


class FromCommandLine(_Strict):
    """A value given when the agent is started (--set KEY=VALUE)."""

    from_: Literal["command_line"] = Field(alias="from")


class FromSelfTest(_Strict):
    """A value of the stand's self-test, as `shocklab stand-calibrate --json` stored it."""

    from_: Literal["self_test"] = Field(alias="from")
    file: str = Field(min_length=1)


class FromStand(_Strict):
    """Left out of the recording: the service takes it from the stand's stored self-test."""

    from_: Literal["stand"] = Field(alias="from")


class Constant(_Strict):
    """A fixed value (the plain form `key = value` means the same)."""

    value: str | float | int
    unit: str | None = None


Source = Annotated[
    FromFilename | FromHeader | FromCommandLine | FromSelfTest | FromStand,
    Field(discriminator="from_"),
]


class Mapping(_Strict):
    """A stand model's export layout: CSV dialect, columns, and where the metadata comes from."""

    csv: CsvLayout = CsvLayout()
    columns: Columns
    meta: dict[str, Source | Constant] = Field(default_factory=dict)

    @field_validator("meta", mode="before")
    @classmethod
    def _plain_constants(cls, v: Any) -> Any:
        if not isinstance(v, dict):
            return v
        return {k: {"value": x} if isinstance(x, str | int | float) else x for k, x in v.items()}

    @model_validator(mode="after")
    def _meta_keys(self) -> Mapping:
        for key, source in self.meta.items():
            if key not in META_KEYS:
                raise ValueError(f"meta.{key}: not a known key; known: {', '.join(META_KEYS)}")
            units = META_KEYS[key][1]
            unit = getattr(source, "unit", None)
            if unit is not None and (units is None or unit not in units):
                known = "none (a text)" if units is None else ", ".join(units)
                raise ValueError(f"meta.{key}: unit {unit!r} is not one of {known}")
            if isinstance(source, FromSelfTest) and key not in SELF_TEST_KEYS:
                raise ValueError(
                    f"meta.{key}: a self-test holds only {' and '.join(SELF_TEST_KEYS)}"
                )
            if isinstance(source, FromStand) and key != "force_delay_s":
                raise ValueError(
                    f"meta.{key}: only force_delay_s can be left to the stand's stored "
                    "self-test (the recording format requires the others in the file); "
                    'use from = "self_test" with the file `shocklab stand-calibrate --json` wrote'
                )
        return self

    def command_line_keys(self) -> list[str]:
        """Metadata keys whose value must be given when the agent starts."""
        return [k for k, s in self.meta.items() if isinstance(s, FromCommandLine)]


def parse_mapping(text: str, where: str = "mapping") -> Mapping:
    """A mapping from TOML text; MappingError names the key that is wrong."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MappingError(f"{where}: not valid TOML: {exc}") from None
    try:
        return Mapping.model_validate(doc)
    except ValidationError as exc:
        problems = "; ".join(_problem(e) for e in exc.errors())
        raise MappingError(f"{where}: {problems}") from None


def _problem(err: Any) -> str:
    loc = ".".join(str(p) for p in err["loc"] if not str(p).startswith("From"))
    msg = str(err["msg"]).removeprefix("Value error, ")
    return f"{loc}: {msg}" if loc else msg


def load_mapping(path: Path) -> Mapping:
    """Read and check a mapping file."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise MappingError(f"{path}: {exc.strerror or exc}") from None
    return parse_mapping(text, str(path))


def with_vin_from(mapping: Mapping, spec: str) -> Mapping:
    """The mapping with the VIN taken from SPEC: header:KEY, filename:PATTERN or command_line."""
    kind, _, arg = spec.partition(":")
    raw: dict[str, Any] = {"from": kind}
    if kind == "header":
        raw["key"] = arg
    elif kind == "filename":
        raw["pattern"] = arg
    elif kind != "command_line" or arg:
        raise MappingError(f"--vin-from {spec!r}: use header:KEY, filename:PATTERN or command_line")
    doc = mapping.model_dump(by_alias=True, exclude_none=True)
    doc["meta"]["vin"] = raw
    try:
        return Mapping.model_validate(doc)
    except ValidationError as exc:
        raise MappingError(f"--vin-from {spec!r}: {_problem(exc.errors()[0])}") from None
