"""Ingesting one wheel's recording: validate, analyse (fast part), store, queue the rest."""

from __future__ import annotations

import hashlib
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from datetime import timedelta
from functools import cached_property

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from backend import __version__
from backend.diagnostics.errors import CodedError
from backend.diagnostics.phase import analyze_prepared
from backend.diagnostics.pipeline import awaiting_friction, needs_completion
from backend.diagnostics.prepared import prepare
from backend.diagnostics.recording import RecordingError, RecordingIssue
from backend.diagnostics.result import AnalysisResult, Notice
from backend.diagnostics.signals import AnalysisError
from backend.i18n import Msg
from backend.jobs import enqueue
from backend.services.analysis_jobs import (
    COMPLETE_ANALYSIS,
    selftest_notices,
    stand_defaults,
)
from backend.services.recordings import read_upload
from backend.services.view_models import UploadAnswer
from backend.storage.errors import ConflictError
from backend.storage.models import Measurement, Stand, TestSession, Vehicle, Wheel
from backend.storage.repositories import (
    AnalysisRepository,
    MeasurementRepository,
    StandRepository,
    TestSessionRepository,
    VehicleRepository,
    compress_recording,
)
from backend.storage.types import utcnow
from models.recording import Recording
from models.vehicle import ModelLibrary, VehicleModelError
from models.vehicle import Vehicle as VehicleSpec

SESSION_JOIN_WINDOW = timedelta(minutes=30)
# What a recording may be served back as; any other declared type (text/html, ...) is
# stored and served as plain bytes.
RECORDING_CONTENT_TYPES = frozenset(
    {
        "text/csv",
        "text/plain",
        "application/json",
        "application/gzip",
        "application/x-gzip",
        "application/octet-stream",
    }
)
FILENAME_MAX_CHARS = 255  # the column's width
_KEPT_SUFFIX_CHARS = 16
# Compression beside the analyses of concurrent uploads (2 cores: more would only queue).
_COMPRESSION = ThreadPoolExecutor(max_workers=2, thread_name_prefix="compress")


def stored_content_type(declared: str) -> str:
    """The declared media type if it is one a recording may have, else octet-stream."""
    media_type = declared.split(";", 1)[0].strip().lower()
    return media_type if media_type in RECORDING_CONTENT_TYPES else "application/octet-stream"


def stored_filename(name: str) -> str:
    """The uploaded name without control characters, cut to the column's width.

    The cut keeps a short extension (``.csv.gz``'s last part), so the name still says
    what the file is.
    """
    name = "".join(c for c in name if c.isprintable()) or "recording"
    if len(name) <= FILENAME_MAX_CHARS:
        return name
    stem, dot, suffix = name.rpartition(".")
    if not dot or len(suffix) > _KEPT_SUFFIX_CHARS:
        return name[:FILENAME_MAX_CHARS]
    return f"{stem[: FILENAME_MAX_CHARS - len(suffix) - 1]}.{suffix}"


class UploadError(CodedError):
    """A rejected upload: a stable code, a message and details; nothing stored."""


@dataclass(frozen=True)
class Upload:
    """One upload request as the service sees it."""

    data: bytes
    filename: str
    content_type: str
    vin: str
    wheel: str | None = None
    odometer_km: int | None = None
    test_session_id: int | None = None
    idempotency_key: str | None = None
    tyre_pressure_bar: float | None = None
    simulated: bool = False
    # The request body limit: also the file's limit after decompression.
    max_bytes: int | None = None

    @cached_property
    def _content(self) -> hashlib._Hash:
        return hashlib.sha256(self.data)  # once: 0.6 ms for a 20 s recording

    @cached_property
    def sha256(self) -> str:
        """Digest of the file's bytes."""
        return self._content.hexdigest()

    @cached_property
    def request_hash(self) -> str:
        """Digest of what the upload asks for: a replayed key must carry the same request."""
        h = self._content.copy()
        for part in (self.vin, self.wheel, self.odometer_km, self.test_session_id):
            h.update(b"\0" + str(part).encode())
        return h.hexdigest()


@dataclass(frozen=True)
class Caller:
    """Who uploads: the workshop, the user or the stand, and the workshop's vehicle models."""

    workshop_id: int
    user_id: int | None
    stand_id: int | None
    models: ModelLibrary


@dataclass(frozen=True)
class Outcome:
    """The answer: the body, and whether it was created now (201) or replayed (200)."""

    body: UploadAnswer
    created: bool


def answer(session: Session, workshop_id: int, m: Measurement) -> UploadAnswer:
    """The upload answer for a stored measurement: ids and its current result."""
    ts = TestSessionRepository(session, workshop_id).get(m.test_session_id)
    result = AnalysisRepository(session, workshop_id).current(m.id).result
    return UploadAnswer(
        id=m.id,
        test_session_id=m.test_session_id,
        vehicle_id=ts.vehicle_id,
        result=AnalysisResult.model_validate(result),
    )


def _replay(session: Session, caller: Caller, up: Upload) -> Outcome | None:
    if up.idempotency_key is None:
        return None
    m = MeasurementRepository(session, caller.workshop_id).by_idempotency_key(
        up.idempotency_key, caller.stand_id, caller.user_id
    )
    if m is None:
        return None
    if m.request_hash != up.request_hash:
        raise UploadError(
            "idempotency_key_reused",
            Msg("this Idempotency-Key was used for a different upload; use a new key"),
        )
    return Outcome(answer(session, caller.workshop_id, m), created=False)


def _stand_for_reading(session: Session, caller: Caller, stand_name: str | None) -> Stand | None:
    """The stand whose self-test fills missing metadata, if it is registered already."""
    stands = StandRepository(session, caller.workshop_id)
    if caller.stand_id is not None:
        return stands.get(caller.stand_id)
    return stands.by_name(stand_name) if stand_name else None


def _stand(session: Session, caller: Caller, stand_name: str | None) -> Stand | None:
    stands = StandRepository(session, caller.workshop_id)
    if caller.stand_id is not None:
        return stands.get(caller.stand_id)
    if stand_name:
        try:
            return stands.get_or_create(stand_name)
        except ValueError as exc:
            raise UploadError("bad_stand_id", getattr(exc, "words", None) or str(exc)) from None
    return None


def _vehicle(session: Session, caller: Caller, vin: str) -> Vehicle:
    vehicles = VehicleRepository(session, caller.workshop_id)
    vehicle = vehicles.by_vin(vin)
    return vehicle if vehicle is not None else vehicles.add(vin=vin)


def _test_session(
    session: Session, caller: Caller, up: Upload, vehicle: Vehicle, stand: Stand | None
) -> TestSession:
    sessions = TestSessionRepository(session, caller.workshop_id)
    if up.test_session_id is not None:
        ts = sessions.get(up.test_session_id)
        if ts.vehicle_id != vehicle.id:
            raise UploadError(
                "test_session_mismatch",
                Msg(
                    "test session {id} belongs to another vehicle than VIN {vin}",
                    id=ts.id,
                    vin=up.vin,
                ),
            )
        return ts
    now = utcnow()
    ts = sessions.latest_since(vehicle.id, now - SESSION_JOIN_WINDOW)
    if ts is not None:
        return ts
    return sessions.add(
        vehicle.id,
        now,
        odometer_km=up.odometer_km,
        technician_id=caller.user_id,
        stand_id=None if stand is None else stand.id,
    )


def _record_pressure(ts: TestSession, wheel: str, pressure: float | None) -> None:
    if pressure is None:
        return
    # Reassigned, not mutated: the JSON column notices a new value only.
    ts.tyre_pressures = {**(ts.tyre_pressures or {}), wheel: pressure}


def ingest(session: Session, caller: Caller, up: Upload) -> Outcome:
    """Store and analyse one upload, or return the first answer of a repeated one.

    The session must have nothing pending: ingest ends its transactions itself, so that no
    lock is held while it analyses. Raises UploadError (nothing stored) for a bad
    recording or an inconsistent request.
    """
    try:
        return _ingest(session, caller, up)
    except ConflictError as exc:
        if exc.code != "duplicate_idempotency_key":
            raise
        # The same key arrived twice at once: the other request stored it first.
        session.rollback()
        replayed = _replay(session, caller, up)
        if replayed is None:
            raise
        return replayed


def file_vehicle_model(rec: Recording, models: ModelLibrary) -> str | None:
    """The `vehicle_model` the recording's metadata names (checked), or None.

    A vehicle without an assigned model takes it (recording-format.md).
    """
    name = rec.meta.extra.get("vehicle_model")
    if not name:
        return None
    try:
        models.load(name)
    except VehicleModelError as exc:
        raise UploadError(
            "unknown_vehicle_model", Msg("metadata vehicle_model: {reason}", reason=exc.reason)
        ) from None
    return name


def assigned_model(models: ModelLibrary, name: str | None) -> VehicleSpec | None:
    """The vehicle's model to analyse with (None: identify one from the recording).

    A model that no longer loads (its file removed or broken) refuses the upload with a
    coded error that names the model, never the server's path.
    """
    if not name:
        return None
    try:
        return models.load(name)
    except VehicleModelError as exc:
        why = exc.reason if name in models.files() else "its file is no longer there"
        raise UploadError(
            "vehicle_model_unavailable",
            Msg(
                "the vehicle's model {name!r} cannot be used ({why}): assign another "
                "vehicle model to the vehicle, or ask the admin to restore the "
                "model's file",
                name=name,
                why=why,
            ),
            vehicle_model=name,
        ) from None


def _parse(up: Upload) -> tuple[Recording, list[RecordingIssue], str]:
    """Read and validate the file and check it against the form; the wheel it is of."""
    try:
        rec, issues = read_upload(up.data, up.filename, up.max_bytes)
    except RecordingError as exc:
        raise UploadError("invalid_recording", exc.words, detail=exc.as_detail()) from None
    file_wheel = rec.meta.wheel
    wheel = up.wheel or file_wheel
    if up.wheel is not None and up.wheel != file_wheel:
        raise UploadError(
            "wheel_mismatch",
            Msg(
                "the form says wheel {wheel} but the recording's metadata says {file_wheel}",
                wheel=up.wheel,
                file_wheel=file_wheel,
            ),
        )
    if rec.meta.vehicle_vin and rec.meta.vehicle_vin.upper() != up.vin:
        raise UploadError(
            "vin_mismatch",
            Msg(
                "the form says VIN {vin} but the recording's metadata says {vehicle_vin}",
                vin=up.vin,
                vehicle_vin=rec.meta.vehicle_vin,
            ),
        )
    assert wheel is not None  # the reader requires it
    return rec, issues, wheel


def _earlier(
    session: Session, caller: Caller, vehicle: Vehicle | None, wheel: str, sha: str
) -> Outcome | None:
    """The first answer for byte-identical content of the same vehicle and wheel, if any."""
    if vehicle is None:
        return None
    measurements = MeasurementRepository(session, caller.workshop_id, stand_id=caller.stand_id)
    earlier = measurements.same_recording(vehicle.id, Wheel(wheel), sha)
    return None if earlier is None else Outcome(answer(session, caller.workshop_id, earlier), False)


@dataclass(frozen=True)
class _Known:
    """What the read before the analysis found: the vehicle, its model, the stand.

    The model name is copied out: after the read transaction ends (SQLite) the vehicle
    object is expired, and reading it again would start a transaction, and take the
    write lock, for the whole analysis.
    """

    vehicle: Vehicle | None
    stand: Stand | None
    model_name: str | None
    plate_mass_kg: float | None
    force_delay_s: float | None
    selftest: list[Notice]  # read with the stand: its self-test's recommendation


def _read(
    session: Session, caller: Caller, up: Upload, rec: Recording, wheel: str
) -> Outcome | _Known:
    """An earlier answer to return, or what the analysis needs."""
    replayed = _replay(session, caller, up)
    if replayed is not None:
        return replayed
    known = VehicleRepository(session, caller.workshop_id).by_vin(up.vin)
    earlier = _earlier(session, caller, known, wheel, up.sha256)
    if earlier is not None:
        return earlier
    stand = _stand_for_reading(session, caller, rec.meta.stand_id)
    plate_mass, delay = stand_defaults(stand)
    assigned = None if known is None else known.vehicle_model_name
    return _Known(
        known,
        stand,
        assigned or file_vehicle_model(rec, caller.models),
        plate_mass,
        delay,
        selftest_notices(stand),
    )


@dataclass
class _Parsed:
    """The validated upload and what its analysis needs besides the database."""

    up: Upload
    rec: Recording
    wheel: str
    notices: list[Notice]

    def analyse(self, caller: Caller, known: _Known, model_name: str | None) -> AnalysisResult:
        """The fast analysis with the vehicle's model (`model_name`)."""
        model = assigned_model(caller.models, model_name)
        try:
            prep = prepare(self.rec, known.plate_mass_kg, known.force_delay_s, self.notices, model)
            return analyze_prepared(prep, model)
        except AnalysisError as exc:
            raise UploadError("invalid_recording", exc.words, detail=exc.as_detail()) from None


def _ingest(session: Session, caller: Caller, up: Upload) -> Outcome:
    rec, issues, wheel = _parse(up)
    parsed = _Parsed(up, rec, wheel, Notice.of_issues(issues))
    # No database lock is held while the CPU works unless it is the vehicle's own.
    if session.get_bind().dialect.name == "postgresql":
        return _ingest_under_vehicle_lock(session, caller, parsed)
    return _ingest_read_analyse_write(session, caller, parsed)


def _ingest_under_vehicle_lock(session: Session, caller: Caller, p: _Parsed) -> Outcome:
    """PostgreSQL: one transaction, serialised per vehicle by an advisory lock.

    A transaction-scoped advisory lock on (workshop, VIN): what the read finds (no
    earlier upload of the same file, the vehicle's model) stays true until the write
    commits, so nothing is read twice.
    """
    key = int.from_bytes(hashlib.sha256(p.up.vin.encode()).digest()[:4], "big", signed=True)
    session.execute(select(func.pg_advisory_xact_lock(caller.workshop_id, key)))
    known = _read(session, caller, p.up, p.rec, p.wheel)
    if isinstance(known, Outcome):
        return known
    # zlib releases the interpreter lock: the recording compresses beside the analysis.
    compressing = _COMPRESSION.submit(compress_recording, p.up.data)
    p.notices.extend(known.selftest)
    result = p.analyse(caller, known, known.model_name)
    vehicle = known.vehicle or _vehicle(session, caller, p.up.vin)
    stand = known.stand or _stand(session, caller, p.rec.meta.stand_id)
    return _write(session, caller, p, known, vehicle, stand, result, compressing)


def _ingest_read_analyse_write(session: Session, caller: Caller, p: _Parsed) -> Outcome:
    """SQLite: a short read, the analysis outside any transaction, one short write.

    SQLite's only lock is the whole database's: holding it through the analysis would
    serialise every workshop's uploads. So the write checks again what the read found.
    """
    known = _read(session, caller, p.up, p.rec, p.wheel)
    if isinstance(known, Outcome):
        return known
    compressing = _COMPRESSION.submit(compress_recording, p.up.data)
    session.rollback()  # ends the read transaction (and with it the write lock)
    p.notices.extend(known.selftest)
    result = p.analyse(caller, known, known.model_name)
    replayed = _replay(session, caller, p.up)
    if replayed is not None:
        return replayed
    vehicle = _vehicle(session, caller, p.up.vin)
    earlier = _earlier(session, caller, vehicle, p.wheel, p.up.sha256)
    if earlier is not None:
        return earlier
    stand = _stand(session, caller, p.rec.meta.stand_id)
    return _write(session, caller, p, known, vehicle, stand, result, compressing)


def _write(
    session: Session,
    caller: Caller,
    p: _Parsed,
    known: _Known,
    vehicle: Vehicle,
    stand: Stand | None,
    result: AnalysisResult,
    compressing: Future[bytes],
) -> Outcome:
    """Store the measurement, its first analysis and its job, and commit."""
    up, rec, wheel = p.up, p.rec, p.wheel
    if vehicle.vehicle_model_name is None:
        vehicle.vehicle_model_name = file_vehicle_model(rec, caller.models)
    if vehicle.vehicle_model_name != known.model_name:
        # The vehicle's model changed since the read: analyse with the new one (rare).
        result = p.analyse(caller, known, vehicle.vehicle_model_name)
    ts = _test_session(session, caller, up, vehicle, stand)
    _record_pressure(ts, wheel, up.tyre_pressure_bar or rec.meta.tyre_pressure_bar)
    m = MeasurementRepository(session, caller.workshop_id).add(
        ts.id,
        Wheel(wheel),
        up.data,
        compressed=compressing.result(),
        sha256=up.sha256,
        filename=stored_filename(up.filename),
        content_type=stored_content_type(up.content_type),
        sample_rate_hz=rec.sample_rate_hz,
        duration_s=rec.duration_s,
        simulated=rec.meta.simulated or up.simulated,
        idempotency_key=up.idempotency_key,
        request_hash=up.request_hash,
        uploaded_by_stand_id=caller.stand_id,
        uploaded_by_user_id=caller.user_id,
    )
    if needs_completion(result):  # a joint-play test has no slow part: friction stays null
        job = enqueue(
            session,
            caller.workshop_id,
            COMPLETE_ANALYSIS,
            {"measurement_id": m.id},
            stand_id=caller.stand_id,
        )
        result = awaiting_friction(result, job.id)
    doc = result.model_dump(mode="json")
    AnalysisRepository(session, caller.workshop_id).add_first(m, doc, __version__)
    session.commit()
    return Outcome(
        UploadAnswer(id=m.id, test_session_id=ts.id, vehicle_id=vehicle.id, result=result),
        created=True,
    )
