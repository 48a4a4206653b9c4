"""In-memory stand recording (stand-recording/1) and its CSV and JSON writers."""

from __future__ import annotations

import gzip
import hashlib
import io
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

FORMAT_ID = "stand-recording/1"
WHEELS = ("FL", "FR", "RL", "RR")
MODES = ("vertical", "lateral", "mixed")

REQUIRED_COLUMNS = ("time_s", "plate_displacement_m", "plate_force_N")
OPTIONAL_COLUMNS = (
    "plate_acceleration_m_s2",
    "lateral_force_N",
    "plate_lateral_displacement_m",
)
ALL_COLUMNS = REQUIRED_COLUMNS + OPTIONAL_COLUMNS

# Metadata keys with a defined meaning; every other key is kept as free-form text.
KNOWN_META_KEYS = (
    "wheel",
    "plate_mass_kg",
    "static_force_N",
    "stand_id",
    "recorded_at",
    "vehicle_vin",
    "operator",
    "excitation_amplitude_m",
    "mode",
    "force_delay_s",
    "tyre_pressure_bar",
    "simulated",
)


@dataclass(frozen=True)
class RecordingMeta:
    """Metadata of one wheel's recording; keys as in the recording format."""

    wheel: str | None
    plate_mass_kg: float | None
    static_force_n: float | None = None
    stand_id: str | None = None
    recorded_at: str | None = None
    vehicle_vin: str | None = None
    operator: str | None = None
    excitation_amplitude_m: float | None = None
    mode: str = "vertical"
    force_delay_s: float | None = None
    tyre_pressure_bar: float | None = None
    simulated: bool = False
    extra: dict[str, str] = field(default_factory=dict)

    def as_pairs(self) -> list[tuple[str, str]]:
        """Metadata as (key, text) pairs in the format's key names, absent values left out."""
        values: dict[str, object] = {
            "wheel": self.wheel,
            "plate_mass_kg": self.plate_mass_kg,
            "static_force_N": self.static_force_n,
            "stand_id": self.stand_id,
            "recorded_at": self.recorded_at,
            "vehicle_vin": self.vehicle_vin,
            "operator": self.operator,
            "excitation_amplitude_m": self.excitation_amplitude_m,
            "mode": self.mode,
            "force_delay_s": self.force_delay_s,
            "tyre_pressure_bar": self.tyre_pressure_bar,
            "simulated": "true" if self.simulated else None,
        }
        pairs = [(k, _text(v)) for k, v in values.items() if v is not None]
        return pairs + sorted(self.extra.items())


def _text(v: object) -> str:
    if isinstance(v, float):
        # float(): a numpy float64 (e.g. from round(np.float64, 3)) reprs as "np.float64(...)".
        return repr(float(v))
    return str(v)


@dataclass(frozen=True)
class Recording:
    """One wheel's stand recording: metadata and channels in SI units.

    `channels` maps the format's column names to equally long float arrays;
    `time_s`, `plate_displacement_m` and `plate_force_N` are always present.
    """

    meta: RecordingMeta
    channels: dict[str, NDArray[np.float64]]

    @property
    def time_s(self) -> NDArray[np.float64]:
        return self.channels["time_s"]

    @property
    def plate_displacement_m(self) -> NDArray[np.float64]:
        return self.channels["plate_displacement_m"]

    @property
    def plate_force_n(self) -> NDArray[np.float64]:
        return self.channels["plate_force_N"]

    @property
    def plate_acceleration_m_s2(self) -> NDArray[np.float64] | None:
        return self.channels.get("plate_acceleration_m_s2")

    @property
    def sample_rate_hz(self) -> float:
        t = self.time_s
        return float((len(t) - 1) / (t[-1] - t[0])) if len(t) > 1 else 0.0

    @property
    def duration_s(self) -> float:
        t = self.time_s
        return float(t[-1] - t[0]) if len(t) else 0.0

    def column_names(self) -> list[str]:
        """Present columns in the format's canonical order."""
        return [c for c in ALL_COLUMNS if c in self.channels]


# Significant digits per column: below each sensor's resolution loss is nil.
_CSV_FORMATS = {
    "time_s": "%.6f",
    "plate_displacement_m": "%.9f",
    "plate_force_N": "%.4f",
    "plate_acceleration_m_s2": "%.5f",
    "lateral_force_N": "%.4f",
    "plate_lateral_displacement_m": "%.9f",
}


def to_csv(rec: Recording) -> str:
    """The recording as stand-recording/1 CSV text."""
    buf = io.StringIO()
    buf.write(f"# format: {FORMAT_ID}\n")
    for k, v in rec.meta.as_pairs():
        buf.write(f"# {k}: {v}\n")
    cols = rec.column_names()
    data = np.column_stack([rec.channels[c] for c in cols])
    np.savetxt(
        buf,
        data,
        fmt=[_CSV_FORMATS[c] for c in cols],
        delimiter=",",
        header=",".join(cols),
        comments="",
    )
    return buf.getvalue()


def to_json(rec: Recording) -> str:
    """The recording as stand-recording/1 JSON text."""
    meta: dict[str, object] = {}
    for k, v in rec.meta.as_pairs():
        meta[k] = v
    for k in (
        "plate_mass_kg",
        "static_force_N",
        "excitation_amplitude_m",
        "force_delay_s",
        "tyre_pressure_bar",
    ):
        if k in meta:
            meta[k] = float(meta[k])  # type: ignore[arg-type]
    if rec.meta.simulated:
        meta["simulated"] = True
    doc = {
        "format": FORMAT_ID,
        "meta": meta,
        "channels": {c: rec.channels[c].tolist() for c in rec.column_names()},
    }
    return json.dumps(doc, separators=(",", ":"))


def write_recording(rec: Recording, path: str) -> None:
    """Write a recording; the format follows the suffix (.csv or .json, optionally .gz)."""
    p = Path(path)
    suffixes = [s.lower() for s in p.suffixes]
    gz = bool(suffixes) and suffixes[-1] == ".gz"
    kind = suffixes[-2] if gz and len(suffixes) > 1 else (suffixes[-1] if suffixes else "")
    if kind == ".csv":
        text = to_csv(rec)
    elif kind == ".json":
        text = to_json(rec)
    else:
        raise ValueError(f"{path}: output must end in .csv or .json (optionally .gz)")
    data = text.encode("utf-8")
    p.write_bytes(gzip.compress(data, mtime=0) if gz else data)


def recording_sha256(rec: Recording) -> str:
    """SHA-256 of a recording's metadata pairs and channel samples (hex)."""
    h = hashlib.sha256()
    for k, v in rec.meta.as_pairs():
        h.update(f"{k}={v}\n".encode())
    for name in sorted(rec.channels):
        h.update(name.encode())
        h.update(np.ascontiguousarray(rec.channels[name], dtype="<f8").tobytes())
    return h.hexdigest()
