"""A vehicle's whole record as one zip: JSON of its rows and its raw recordings."""

from __future__ import annotations

import json
import re
import zipfile
from datetime import datetime
from enum import Enum
from pathlib import PurePosixPath
from typing import IO, Any

from sqlalchemy import inspect
from sqlalchemy.orm import Session

from backend import __version__
from backend.storage.models import Base, Measurement
from backend.storage.repositories import (
    AnalysisRepository,
    MeasurementRepository,
    TestSessionRepository,
    VehicleRepository,
)
from backend.storage.types import utcnow

EXPORT_FORMAT = "shocklab-vehicle-export/1"
# Columns that are files in the archive, not JSON values.
_BLOB_COLUMNS = {"recording_gz"}


def _value(value: Any) -> Any:
    if isinstance(value, datetime):
        return value.isoformat()
    if isinstance(value, Enum):
        return value.value
    return value


def _row(obj: Base) -> dict[str, Any]:
    attrs = inspect(obj).mapper.column_attrs
    return {a.key: _value(getattr(obj, a.key)) for a in attrs if a.key not in _BLOB_COLUMNS}


def _recording_path(m: Measurement) -> str:
    # Only the base name, with anything unusual replaced: no path tricks inside the zip.
    name = re.sub(r"[^A-Za-z0-9._-]", "_", PurePosixPath(m.filename).name) or "recording"
    return f"recordings/{m.id}-{m.wheel.value}-{name}"


def write_vehicle_archive(
    session: Session, workshop_id: int, vehicle_id: int, out: IO[bytes]
) -> None:
    """Write the vehicle, its sessions, measurements, analyses and recordings as a zip."""
    vehicle = VehicleRepository(session, workshop_id).get(vehicle_id)
    sessions = TestSessionRepository(session, workshop_id).for_vehicle(vehicle.id)
    measurements = MeasurementRepository(session, workshop_id).for_sessions(
        [s.id for s in sessions]
    )
    analyses = AnalysisRepository(session, workshop_id).for_measurements(
        [m.id for m in measurements]
    )
    doc = {
        "format": EXPORT_FORMAT,
        "exported_at": utcnow().isoformat(),
        "shocklab_version": __version__,
        "vehicle": _row(vehicle),
        "test_sessions": [_row(s) for s in sessions],
        "measurements": [_row(m) | {"recording_file": _recording_path(m)} for m in measurements],
        "analyses": [_row(a) for a in analyses],
    }
    with zipfile.ZipFile(out, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("vehicle.json", json.dumps(doc, indent=2, ensure_ascii=False))
        for m in measurements:
            # One recording in memory at a time; they are deferred columns.
            archive.writestr(_recording_path(m), MeasurementRepository.recording(m))
            session.expire(m, ["recording_gz"])
