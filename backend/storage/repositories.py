"""Repositories: every query goes through them, filtered by the workshop they were opened for.

A repository opened for a stand (stand_id given) sees only the rows that stand produced;
tables without such a column are invisible to it.
"""

from __future__ import annotations

import gzip
import hashlib
import re
from collections.abc import Callable, Sequence
from datetime import datetime, timedelta
from typing import Any, ClassVar, Generic, TypeVar

from sqlalchemy import Select, delete, false, func, or_, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import InstrumentedAttribute, Session

from backend.diagnostics.recording import is_gzip
from backend.i18n import Msg
from backend.storage.credentials import (
    STAND_KEY_SHOWN,
    hash_password,
    new_stand_key,
    stand_key_digest,
)
from backend.storage.errors import ConflictError, NotFoundError
from backend.storage.models import (
    STAND_NAME_PATTERN,
    Analysis,
    DiscrepancyRun,
    Job,
    JobStatus,
    Measurement,
    Role,
    SignInFailure,
    Stand,
    StandKey,
    TenantOwned,
    TestSession,
    User,
    Vehicle,
    Wheel,
    Workshop,
    idempotency_scope,
)
from backend.storage.types import utcnow

M = TypeVar("M", bound=TenantOwned)
KEY_TOUCH_INTERVAL = timedelta(minutes=1)


def compress_recording(recording: bytes, level: int = 1) -> bytes:
    """A recording gzipped for storage: lossless, and the same bytes for the same recording.

    Level 1: 3x faster than level 3 on a 20 s recording, for 2 % more bytes. A file that
    arrived gzipped (as the stand agent sends it) is wrapped in stored blocks instead:
    compressing it again saves no byte and cost 7-9 ms of the upload (0.1 ms wrapped).
    """
    return gzip.compress(recording, compresslevel=0 if is_gzip(recording) else level, mtime=0)


def _flush(session: Session, code: str, message: str) -> None:
    """Flush, turning a unique-constraint violation into a ConflictError."""
    try:
        session.flush()
    except IntegrityError as exc:
        raise ConflictError(code, message) from exc


def _like(text: str) -> str:
    """A LIKE pattern matching the text anywhere, its wildcards escaped."""
    escaped = text.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_")
    return f"%{escaped}%"


def _plate_key(text: str) -> str:
    """A registration as it is compared: upper case, without spaces and hyphens."""
    return "".join(ch for ch in text.upper() if ch not in " -")


def _plate_column() -> Any:
    """`_plate_key` of the registration column, in SQL (SQLite and PostgreSQL alike)."""
    return func.replace(func.replace(func.upper(Vehicle.registration), " ", ""), "-", "")


def lock_workshop(session: Session, workshop_id: int) -> None:
    """Serialise this workshop's transactions that call it, until commit: a row lock on
    PostgreSQL; on SQLite every write transaction holds the one write lock anyway."""
    session.scalar(select(Workshop.id).where(Workshop.id == workshop_id).with_for_update())


class WorkshopRepository:
    """Workshops themselves: the one table above the tenants (used by the admin CLI)."""

    def __init__(self, session: Session) -> None:
        self.session = session

    def create(self, name: str) -> Workshop:
        """Add a workshop; ConflictError if the name is taken."""
        workshop = Workshop(name=name)
        self.session.add(workshop)
        _flush(self.session, "duplicate_workshop", f"workshop {name!r} already exists")
        return workshop

    def by_name(self, name: str) -> Workshop:
        """The workshop of that name."""
        workshop = self.session.scalar(select(Workshop).where(Workshop.name == name))
        if workshop is None:
            raise NotFoundError("workshop", repr(name))
        return workshop


def users_for_login(session: Session, email: str, workshop: str | None = None) -> Sequence[User]:
    """The active users with that email in every workshop (or the named one), oldest first:
    sign-in knows nothing else, and an address may have an account in several workshops."""
    stmt = select(User).where(User.email == email.lower(), User.disabled_at.is_(None))
    if workshop is not None:
        stmt = stmt.join(Workshop, Workshop.id == User.workshop_id).where(Workshop.name == workshop)
    return session.scalars(stmt.order_by(User.id)).all()


def stand_key_for_request(session: Session, key: str) -> StandKey | None:
    """The unrevoked stand key with that plaintext, in any workshop: the key is all we have."""
    return session.scalar(
        select(StandKey).where(
            StandKey.digest == stand_key_digest(key), StandKey.revoked_at.is_(None)
        )
    )


class Scoped(Generic[M]):
    """Base of the tenant repositories: queries are filtered by workshop (and stand)."""

    model: ClassVar[type[Any]]
    resource: ClassVar[str]
    # The column naming the stand that produced a row, for stand-scoped repositories.
    stand_column: ClassVar[str | None] = None

    def __init__(self, session: Session, workshop_id: int, *, stand_id: int | None = None) -> None:
        self.session = session
        self.workshop_id = workshop_id
        self.stand_id = stand_id

    def _select(self) -> Select[tuple[M]]:
        stmt = select(self.model).where(self.model.workshop_id == self.workshop_id)
        if self.stand_id is not None:
            if self.stand_column is None:
                return stmt.where(false())
            column: InstrumentedAttribute[Any] = getattr(self.model, self.stand_column)
            stmt = stmt.where(column == self.stand_id)
        return stmt

    def get(self, object_id: int) -> M:
        """The object with that id; NotFoundError if it is not visible here."""
        obj = self.session.scalar(self._select().where(self.model.id == object_id))
        if obj is None:
            raise NotFoundError(self.resource, object_id)
        return obj

    def _page(
        self, stmt: Select[tuple[M]], limit: int, offset: int, *order: Any
    ) -> tuple[Sequence[M], int]:
        total = self.session.scalar(select(func.count()).select_from(stmt.subquery())) or 0
        ordered = stmt.order_by(*order, self.model.id)
        return self.session.scalars(ordered.limit(limit).offset(offset)).all(), total


class UserRepository(Scoped[User]):
    """The users of a workshop."""

    model = User
    resource = "user"

    def list(self) -> Sequence[User]:
        """All users, active and disabled."""
        return self.session.scalars(self._select().order_by(User.id)).all()

    def create(self, email: str, password: str, role: Role) -> User:
        """Add a user with an argon2 hash of the password; ConflictError if the email is taken."""
        user = User(
            workshop_id=self.workshop_id,
            email=email.lower(),
            password_hash=hash_password(password),
            role=role,
        )
        self.session.add(user)
        # The email is unique within the workshop only: the conflict tells its own admin
        # nothing about other workshops.
        _flush(
            self.session,
            "duplicate_email",
            f"a user with email {email!r} already exists in this workshop",
        )
        return user

    def by_email(self, email: str) -> User:
        """The user (active or disabled) with that email in this workshop."""
        user = self.session.scalar(self._select().where(User.email == email.strip().lower()))
        if user is None:
            raise NotFoundError(self.resource, repr(email))
        return user

    def active(self, user_id: int) -> User:
        """The user if not disabled; NotFoundError otherwise."""
        user = self.get(user_id)
        if user.disabled_at is not None:
            raise NotFoundError(self.resource, user_id)
        return user

    def disable(self, user_id: int) -> User:
        """Revoke a user's access; their tokens stop working at once."""
        user = self.get(user_id)
        if user.disabled_at is None:
            user.disabled_at = utcnow()
            self.session.flush()
        return user

    def enable(self, user_id: int) -> User:
        """Give a disabled user access again; the tokens they had before stay revoked."""
        user = self.get(user_id)
        if user.disabled_at is not None:
            user.disabled_at = None
            user.token_generation += 1
            self.session.flush()
        return user

    def revoke_tokens(self, user_id: int) -> User:
        """End every token issued to the user so far; they sign in again."""
        user = self.get(user_id)
        user.token_generation += 1
        self.session.flush()
        return user

    def set_password_hash(self, user_id: int, password_hash: str) -> User:
        """Replace the user's password (hashed by the caller, outside the transaction: an
        argon2 hash takes 0.4 s) and end their tokens."""
        user = self.get(user_id)
        user.password_hash = password_hash
        user.token_generation += 1
        self.session.flush()
        return user


class StandRepository(Scoped[Stand]):
    """The stands of a workshop."""

    model = Stand
    resource = "stand"

    def list(self) -> Sequence[Stand]:
        """The workshop's stands, by name."""
        return self.session.scalars(self._select().order_by(Stand.name)).all()

    def by_name(self, name: str) -> Stand | None:
        """The stand with that identifier, if registered."""
        return self.session.scalar(self._select().where(Stand.name == name))

    def get_or_create(self, name: str) -> Stand:
        """The stand with that identifier, registered on first use; ValueError if malformed."""
        if not re.fullmatch(STAND_NAME_PATTERN, name):
            raise ValueError(f"a stand id is letters, digits, '.', '_' or '-', got {name!r}")
        stand = self.by_name(name)
        if stand is None:
            stand = Stand(workshop_id=self.workshop_id, name=name)
            self.session.add(stand)
            _flush(self.session, "duplicate_stand", f"stand {name!r} was registered meanwhile")
        return stand


class StandKeyRepository(Scoped[StandKey]):
    """The API keys of a workshop's stands."""

    model = StandKey
    resource = "stand key"

    def list(self) -> Sequence[tuple[StandKey, Stand]]:
        """Every key (revoked ones too) with its stand."""
        stmt = (
            self._select()
            .add_columns(Stand)
            .join(Stand, Stand.id == StandKey.stand_id)
            .order_by(StandKey.id)
        )
        return [(key, stand) for key, stand in self.session.execute(stmt)]

    def issue(self, stand_name: str) -> tuple[StandKey, Stand, str]:
        """A new key for the stand (registered if new); the plaintext is returned only here."""
        stand = StandRepository(self.session, self.workshop_id).get_or_create(stand_name)
        plaintext = new_stand_key()
        key = StandKey(
            workshop_id=self.workshop_id,
            stand_id=stand.id,
            prefix=plaintext[:STAND_KEY_SHOWN],
            digest=stand_key_digest(plaintext),
        )
        self.session.add(key)
        self.session.flush()
        return key, stand, plaintext

    def revoke(self, key_id: int) -> tuple[StandKey, Stand]:
        """Revoke a key; it is refused from then on."""
        key = self.get(key_id)
        if key.revoked_at is None:
            key.revoked_at = utcnow()
            self.session.flush()
        return key, StandRepository(self.session, self.workshop_id).get(key.stand_id)

    def by_prefix(self, prefix: str) -> StandKey:
        """The one key whose shown prefix starts with the text (none or several: an error)."""
        keys = self.session.scalars(
            self._select().where(StandKey.prefix.startswith(prefix, autoescape=True))
        ).all()
        if not keys:
            raise NotFoundError(self.resource, repr(prefix))
        if len(keys) > 1:
            raise ConflictError(
                "ambiguous_prefix",
                Msg("{value} stand keys start with {prefix!r}", value=len(keys), prefix=prefix),
            )
        return keys[0]

    @staticmethod
    def touch_due(key: StandKey) -> bool:
        """Whether the key's last use is older than a minute (so `touch` would write)."""
        now = utcnow()
        last = key.last_used_at
        if last is not None and last.tzinfo is None:
            last = last.replace(tzinfo=now.tzinfo)
        # Every upload would otherwise be one more write transaction.
        return last is None or now - last >= KEY_TOUCH_INTERVAL

    def touch(self, key: StandKey) -> bool:
        """Record that the key was just used (at most once a minute); True if it wrote."""
        if not self.touch_due(key):
            return False
        key.last_used_at = utcnow()
        self.session.flush()
        return True


class VehicleRepository(Scoped[Vehicle]):
    """The vehicles of a workshop."""

    model = Vehicle
    resource = "vehicle"

    def search(self, q: str | None, limit: int, offset: int) -> tuple[Sequence[Vehicle], int]:
        """A page of vehicles matching q, the most recently tested first, and the total count.

        q matches the VIN, the registration with or without its spaces and hyphens
        ("SL 202 AG" finds "SL-202-AG"), the make, the model and the vehicle model's name.
        """
        stmt = self._select()
        if q:
            pattern = _like(q)
            plate = _like(_plate_key(q) or q)
            stmt = stmt.where(
                or_(
                    Vehicle.vin.ilike(pattern, escape="\\"),
                    _plate_column().like(plate, escape="\\"),
                    Vehicle.make.ilike(pattern, escape="\\"),
                    Vehicle.model.ilike(pattern, escape="\\"),
                    Vehicle.vehicle_model_name.ilike(pattern, escape="\\"),
                )
            )
        last_test = (
            select(func.max(TestSession.started_at))
            .where(TestSession.vehicle_id == Vehicle.id)
            .scalar_subquery()
        )
        return self._page(stmt, limit, offset, last_test.desc().nulls_last())

    def by_vin(self, vin: str) -> Vehicle | None:
        """The vehicle with that VIN in this workshop, if registered."""
        return self.session.scalar(self._select().where(Vehicle.vin == vin))

    def add(self, **fields: Any) -> Vehicle:
        """Add a vehicle; ConflictError if its VIN is already registered here."""
        vehicle = Vehicle(workshop_id=self.workshop_id, **fields)
        self.session.add(vehicle)
        _flush(self.session, "duplicate_vin", f"a vehicle with VIN {vehicle.vin} already exists")
        return vehicle

    def update(self, vehicle_id: int, **changes: Any) -> Vehicle:
        """Change some fields of a vehicle; ConflictError if the new VIN is taken."""
        vehicle = self.get(vehicle_id)
        for name, value in changes.items():
            setattr(vehicle, name, value)
        _flush(self.session, "duplicate_vin", f"a vehicle with VIN {vehicle.vin} already exists")
        return vehicle

    def delete(self, vehicle_id: int) -> None:
        """Delete a vehicle; the database cascades to its sessions, measurements, analyses."""
        self.session.delete(self.get(vehicle_id))
        self.session.flush()


class TestSessionRepository(Scoped[TestSession]):
    """Test sessions (visits of a vehicle)."""

    __test__ = False  # not a pytest test class, despite the name
    model = TestSession
    resource = "test session"

    def add(self, vehicle_id: int, started_at: datetime, **fields: Any) -> TestSession:
        """Open a session for a vehicle of this workshop."""
        VehicleRepository(self.session, self.workshop_id).get(vehicle_id)
        test_session = TestSession(
            workshop_id=self.workshop_id, vehicle_id=vehicle_id, started_at=started_at, **fields
        )
        self.session.add(test_session)
        self.session.flush()
        return test_session

    def latest_since(self, vehicle_id: int, since: datetime) -> TestSession | None:
        """The vehicle's most recent session started at or after `since`, if any."""
        stmt = self._select().where(
            TestSession.vehicle_id == vehicle_id, TestSession.started_at >= since
        )
        return self.session.scalar(stmt.order_by(TestSession.started_at.desc()).limit(1))

    def for_vehicle(self, vehicle_id: int) -> Sequence[TestSession]:
        """The sessions of a vehicle, oldest first."""
        return self.for_vehicles([vehicle_id])

    def for_vehicles(self, vehicle_ids: Sequence[int]) -> Sequence[TestSession]:
        """The sessions of the given vehicles, oldest first."""
        stmt = self._select().where(TestSession.vehicle_id.in_(vehicle_ids))
        return self.session.scalars(stmt.order_by(TestSession.started_at, TestSession.id)).all()


class MeasurementRepository(Scoped[Measurement]):
    """Measurements; the raw recording is stored gzip-compressed with its SHA-256."""

    model = Measurement
    resource = "measurement"
    stand_column = "uploaded_by_stand_id"

    def add(
        self,
        test_session_id: int,
        wheel: Wheel,
        recording: bytes,
        compressed: bytes | None = None,
        sha256: str | None = None,
        **fields: Any,
    ) -> Measurement:
        """Store one wheel's recording exactly as uploaded, compressed.

        `compressed` is the recording already gzipped and `sha256` its digest (callers
        compute them outside the write transaction); they must be those of `recording`.
        """
        TestSessionRepository(self.session, self.workshop_id).get(test_session_id)
        measurement = Measurement(
            workshop_id=self.workshop_id,
            test_session_id=test_session_id,
            wheel=wheel,
            recording_gz=compressed if compressed is not None else compress_recording(recording),
            sha256=sha256 or hashlib.sha256(recording).hexdigest(),
            **fields,
        )
        if measurement.idempotency_key is not None:
            measurement.idempotency_scope = idempotency_scope(
                measurement.uploaded_by_stand_id, measurement.uploaded_by_user_id
            )
        self.session.add(measurement)
        _flush(self.session, "duplicate_idempotency_key", "the idempotency key was used before")
        return measurement

    def by_idempotency_key(
        self, key: str, stand_id: int | None, user_id: int | None
    ) -> Measurement | None:
        """The measurement this uploader (the stand, else the user) sent with that key."""
        return self.session.scalar(
            self._select().where(
                Measurement.idempotency_scope == idempotency_scope(stand_id, user_id),
                Measurement.idempotency_key == key,
            )
        )

    def same_recording(self, vehicle_id: int, wheel: Wheel, sha256: str) -> Measurement | None:
        """An earlier measurement of this vehicle's wheel with byte-identical content."""
        stmt = (
            self._select()
            .join(TestSession, TestSession.id == Measurement.test_session_id)
            .where(
                TestSession.vehicle_id == vehicle_id,
                Measurement.wheel == wheel,
                Measurement.sha256 == sha256,
            )
        )
        return self.session.scalar(stmt.order_by(Measurement.id).limit(1))

    def for_sessions(self, session_ids: Sequence[int]) -> Sequence[Measurement]:
        """The measurements of the given test sessions."""
        stmt = self._select().where(Measurement.test_session_id.in_(session_ids))
        return self.session.scalars(stmt.order_by(Measurement.id)).all()

    @staticmethod
    def recording(measurement: Measurement) -> bytes:
        """The raw recording, decompressed."""
        return gzip.decompress(measurement.recording_gz)


class AnalysisRepository(Scoped[Analysis]):
    """Analyses of measurements; a new one becomes current, the old ones stay."""

    model = Analysis
    resource = "analysis"

    def add_current(
        self, measurement_id: int, result: dict[str, Any], code_version: str
    ) -> Analysis:
        """Record a new current analysis of a measurement."""
        measurement = MeasurementRepository(self.session, self.workshop_id).get(measurement_id)
        self.session.execute(
            update(Analysis)
            .where(Analysis.workshop_id == self.workshop_id)
            .where(Analysis.measurement_id == measurement_id, Analysis.is_current)
            .values(is_current=False)
        )
        return self.add_first(measurement, result, code_version)

    def add_first(
        self, measurement: Measurement, result: dict[str, Any], code_version: str
    ) -> Analysis:
        """Record the current analysis of a measurement that has no other current one (one
        just added in this session: no lookup, nothing to supersede)."""
        if measurement.workshop_id != self.workshop_id:
            raise NotFoundError("measurement", measurement.id)
        analysis = Analysis(
            workshop_id=self.workshop_id,
            measurement_id=measurement.id,
            result=result,
            code_version=code_version,
            is_current=True,
        )
        self.session.add(analysis)
        self.session.flush()
        return analysis

    def current(self, measurement_id: int) -> Analysis:
        """The current analysis of a measurement."""
        analysis = self.session.scalar(
            self._select().where(Analysis.measurement_id == measurement_id, Analysis.is_current)
        )
        if analysis is None:
            raise NotFoundError(self.resource, f"of measurement {measurement_id}")
        return analysis

    def for_measurements(self, measurement_ids: Sequence[int]) -> Sequence[Analysis]:
        """Every analysis of the given measurements, oldest first."""
        stmt = self._select().where(Analysis.measurement_id.in_(measurement_ids))
        return self.session.scalars(stmt.order_by(Analysis.id)).all()


def release_abandoned_jobs(
    session: Session, host: str, gone: Callable[[int], bool], max_attempts: int
) -> list[tuple[int, int, str]]:
    """Queue again the running jobs of this host's worker processes that are gone.

    Across workshops: a maintenance step of the workers on `host`. A job that has had
    `max_attempts` already is failed instead (it may be what kills its worker). Jobs of
    other hosts are left alone (their processes cannot be checked from here). Returns
    (workshop id, job id, kind) of the jobs queued again, whose messages are to be sent.
    """
    prefix = f"{host}:"
    running = session.execute(
        select(Job.workshop_id, Job.id, Job.kind, Job.worker, Job.attempts).where(
            Job.status == JobStatus.running, Job.worker.startswith(prefix, autoescape=True)
        )
    ).all()
    queued = []
    for workshop_id, job_id, kind, worker, attempts in running:
        pid = worker[len(prefix) :]
        if not pid.isdigit() or not gone(int(pid)):
            continue
        again = attempts < max_attempts
        values: dict[str, Any] = (
            {"status": JobStatus.queued, "started_at": None, "progress": 0.0, "message": None}
            if again
            else {
                "status": JobStatus.failed,
                "error": f"the worker process {worker} stopped during this job, attempt "
                f"{attempts} of {max_attempts}; retry it",
                "finished_at": utcnow(),
            }
        )
        done = session.execute(
            update(Job)
            .where(Job.id == job_id, Job.status == JobStatus.running, Job.worker == worker)
            .values(**values)
            .execution_options(synchronize_session=False)
        )
        # Another worker of this host may have released it first: only one sends it.
        if again and done.rowcount:  # type: ignore[attr-defined]
            queued.append((workshop_id, job_id, kind))
    return queued


def sign_in_failure_times(session: Session, key: str, since: datetime) -> list[datetime]:
    """The times of the failed sign-ins against `key` after `since`, oldest first."""
    stmt = select(SignInFailure.at).where(SignInFailure.key == key, SignInFailure.at > since)
    return list(session.scalars(stmt.order_by(SignInFailure.at)))


def add_sign_in_failure(session: Session, keys: Sequence[str], at: datetime) -> None:
    """Count a failed sign-in against each key."""
    session.add_all(SignInFailure(key=key, at=at) for key in keys)
    session.flush()


def forget_sign_in_failures(session: Session, key: str | None, before: datetime) -> None:
    """Drop the failures older than `before`, and every one of `key` when given."""
    stale = SignInFailure.at < before
    session.execute(
        delete(SignInFailure).where(stale if key is None else or_(stale, SignInFailure.key == key))
    )


def queued_jobs_before(session: Session, before: datetime) -> list[tuple[int, int, str]]:
    """(workshop id, job id, kind) of every workshop's jobs queued since before `before`."""
    rows = session.execute(
        select(Job.workshop_id, Job.id, Job.kind)
        .where(Job.status == JobStatus.queued, Job.created_at < before)
        .order_by(Job.id)
    )
    return [(workshop_id, job_id, kind) for workshop_id, job_id, kind in rows]


class JobRepository(Scoped[Job]):
    """Background jobs: the API reads them, the worker moves them through their states."""

    model = Job
    resource = "job"
    stand_column = "stand_id"

    def add(self, kind: str, payload: dict[str, Any], stand_id: int | None = None) -> Job:
        """A new queued job."""
        job = Job(
            workshop_id=self.workshop_id,
            kind=kind,
            status=JobStatus.queued,
            payload=payload,
            stand_id=stand_id,
        )
        self.session.add(job)
        self.session.flush()
        return job

    def pending(self, kinds: Sequence[str]) -> Sequence[Job]:
        """The queued and running jobs of these kinds, oldest first."""
        stmt = self._select().where(
            Job.kind.in_(kinds), Job.status.in_((JobStatus.queued, JobStatus.running))
        )
        return self.session.scalars(stmt.order_by(Job.id)).all()

    def _set(self, job_id: int, *conditions: Any, **values: Any) -> bool:
        result = self.session.execute(
            update(Job)
            .where(Job.workshop_id == self.workshop_id, Job.id == job_id, *conditions)
            .values(**values)
            .execution_options(synchronize_session=False)
        )
        return bool(result.rowcount)  # type: ignore[attr-defined]

    def claim(self, job_id: int, worker: str) -> bool:
        """Move a queued job to running by `worker` ("host:pid"); False if it is not queued
        (e.g. a duplicate message)."""
        return self._set(
            job_id,
            Job.status == JobStatus.queued,
            status=JobStatus.running,
            worker=worker,
            started_at=utcnow(),
            finished_at=None,
            attempts=Job.attempts + 1,
            progress=0.0,
            message=None,
        )

    def report(self, job_id: int, fraction: float, message: str | None) -> None:
        """Record the progress of a running job."""
        self._set(job_id, Job.status == JobStatus.running, progress=fraction, message=message)

    def finish(self, job_id: int, result: dict[str, Any]) -> None:
        """Record a job's result."""
        self._set(
            job_id,
            Job.status == JobStatus.running,
            status=JobStatus.done,
            progress=1.0,
            result=result,
            error=None,
            finished_at=utcnow(),
        )

    def fail(self, job_id: int, error: str) -> None:
        """Record a job's failure."""
        self._set(
            job_id,
            Job.status == JobStatus.running,
            status=JobStatus.failed,
            error=error,
            finished_at=utcnow(),
        )

    def requeue(self, job_id: int, stale_before: datetime) -> Job:
        """Queue a failed job again, or one queued before `stale_before` (its message may
        be lost); ConflictError otherwise."""
        job = self.get(job_id)
        if job.status is JobStatus.queued and job.created_at < stale_before:
            return job  # only its message is sent again
        if job.status is not JobStatus.failed:
            raise ConflictError(
                "job_not_failed",
                Msg(
                    "job {job_id} is {value}; only failed jobs and jobs queued for a while retry",
                    job_id=job_id,
                    value=job.status.value,
                ),
            )
        job.status = JobStatus.queued
        job.progress = 0.0
        job.message = None
        job.error = None
        job.result = None
        job.started_at = None
        job.finished_at = None
        self.session.flush()
        return job


class DiscrepancyRunRepository(Scoped[DiscrepancyRun]):
    """Model-discrepancy runs of a workshop's vehicles (invisible to stand keys)."""

    model = DiscrepancyRun
    resource = "discrepancy run"

    def add(self, vehicle_id: int, request: dict[str, Any]) -> DiscrepancyRun:
        """A new run of a vehicle of this workshop, without a result yet."""
        VehicleRepository(self.session, self.workshop_id).get(vehicle_id)
        run = DiscrepancyRun(workshop_id=self.workshop_id, vehicle_id=vehicle_id, request=request)
        self.session.add(run)
        self.session.flush()
        return run

    def for_vehicle(self, vehicle_id: int) -> Sequence[DiscrepancyRun]:
        """The runs of a vehicle, oldest first."""
        stmt = self._select().where(DiscrepancyRun.vehicle_id == vehicle_id)
        return self.session.scalars(stmt.order_by(DiscrepancyRun.id)).all()
