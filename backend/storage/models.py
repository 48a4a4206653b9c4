"""Database tables as SQLAlchemy 2 typed models; every tenant row carries its workshop_id."""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import Any, ClassVar

from sqlalchemy import (
    CheckConstraint,
    Enum,
    ForeignKey,
    Index,
    LargeBinary,
    MetaData,
    String,
    Text,
    UniqueConstraint,
    text,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

from backend.storage.types import JsonDoc, UTCDateTime, utcnow

# Stable constraint names, so migrations can refer to them on both backends.
NAMING_CONVENTION = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_N_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


# A stand's identifier, as in the stand_id metadata of its recordings.
STAND_NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$"
# Longest progress message of a job, characters.
JOB_MESSAGE_LENGTH = 500
SIGN_IN_KEY_LENGTH = 64  # a SHA-256 in hex
WORKER_ID_LENGTH = 300  # host name (up to 253) and process id
VOID_REASON_LENGTH = 500
NOTE_LENGTH = 2000
WORKSHOP_ADDRESS_LENGTH = 300
DEFAULT_TIME_ZONE = "Europe/Warsaw"


class Role(StrEnum):
    """What a user may do in their workshop."""

    technician = "technician"
    admin = "admin"


class JobStatus(StrEnum):
    """Life cycle of a background job."""

    queued = "queued"
    running = "running"
    done = "done"
    failed = "failed"


class Wheel(StrEnum):
    """Wheel positions on the vehicle."""

    FL = "FL"
    FR = "FR"
    RL = "RL"
    RR = "RR"


def _enum(cls: type[StrEnum], name: str) -> Enum:
    # VARCHAR + CHECK rather than a native PostgreSQL type: adding a value needs no ALTER TYPE.
    return Enum(
        cls,
        name=name,
        native_enum=False,
        create_constraint=True,
        length=16,
        values_callable=lambda e: [m.value for m in e],
    )


class Base(DeclarativeBase):
    """Declarative base with the naming convention and the shared column types."""

    metadata = MetaData(naming_convention=NAMING_CONVENTION)
    type_annotation_map: ClassVar[dict[Any, Any]] = {
        datetime: UTCDateTime(),
        dict[str, Any]: JsonDoc,
    }


class TenantOwned:
    """Id and workshop of a row that belongs to one workshop (the repositories filter on it)."""

    id: Mapped[int] = mapped_column(primary_key=True)
    workshop_id: Mapped[int] = mapped_column(ForeignKey("workshops.id"), index=True)


class Workshop(Base):
    """A tenant: one workshop with its users, stands and vehicles."""

    __tablename__ = "workshops"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(100), unique=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    # What its reports print: the customer-facing name, address, logo and local time.
    display_name: Mapped[str | None] = mapped_column(String(100))
    address: Mapped[str | None] = mapped_column(String(WORKSHOP_ADDRESS_LENGTH))
    time_zone: Mapped[str] = mapped_column(String(64), server_default=DEFAULT_TIME_ZONE)
    logo_png: Mapped[bytes | None] = mapped_column(LargeBinary, deferred=True)
    # The language of its dashboard, reports and messages unless a user or a request asks
    # for another (backend.i18n.LANGUAGES).
    language: Mapped[str] = mapped_column(String(2), server_default="en", default="en")

    @property
    def has_logo(self) -> bool:
        """Whether the reports print a logo."""
        return self.logo_png is not None


class User(TenantOwned, Base):
    """A person who signs in with email and password."""

    __tablename__ = "users"
    # Unique within a workshop only: one person may work for two workshops, and a workshop's
    # admin must not learn which addresses other workshops hold.
    __table_args__ = (UniqueConstraint("workshop_id", "email"),)

    email: Mapped[str] = mapped_column(String(254), index=True)
    password_hash: Mapped[str] = mapped_column(String(255))
    role: Mapped[Role] = mapped_column(_enum(Role, "role"))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    disabled_at: Mapped[datetime | None]
    # Carried by the user's tokens: raising it (revocation, a new password) ends them all.
    token_generation: Mapped[int] = mapped_column(default=0, server_default="0")
    # The user's own language; None follows the workshop's.
    language: Mapped[str | None] = mapped_column(String(2))


class Stand(TenantOwned, Base):
    """A vibration test stand with its latest self-test results."""

    __tablename__ = "stands"
    __table_args__ = (UniqueConstraint("workshop_id", "name"),)

    # The stand's own identifier (STAND_NAME_PATTERN).
    name: Mapped[str] = mapped_column(String(64))
    # Used for recordings that lack these values in their metadata.
    plate_mass_kg: Mapped[float | None]
    force_delay_s: Mapped[float | None]
    calibrated_at: Mapped[datetime | None]
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class StandKey(TenantOwned, Base):
    """An API key of one stand; only its SHA-256 digest is kept."""

    __tablename__ = "stand_keys"

    stand_id: Mapped[int] = mapped_column(ForeignKey("stands.id", ondelete="CASCADE"), index=True)
    # The first characters of the key, shown in listings to tell keys apart.
    prefix: Mapped[str] = mapped_column(String(16), index=True)
    digest: Mapped[str] = mapped_column(String(64), unique=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    revoked_at: Mapped[datetime | None]
    last_used_at: Mapped[datetime | None]


class Vehicle(TenantOwned, Base):
    """A customer's vehicle."""

    __tablename__ = "vehicles"
    __table_args__ = (UniqueConstraint("workshop_id", "vin"),)

    vin: Mapped[str] = mapped_column(String(17))
    registration: Mapped[str | None] = mapped_column(String(16))
    make: Mapped[str | None] = mapped_column(String(64))
    model: Mapped[str | None] = mapped_column(String(64))
    year: Mapped[int | None]
    # Name of the vehicle model (models/data TOML) its recordings are analysed with.
    vehicle_model_name: Mapped[str | None] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(default=utcnow, onupdate=utcnow)


class TestSession(TenantOwned, Base):
    """One visit of a vehicle on a stand; holds the measurements of all its wheels."""

    __test__ = False  # not a pytest test class, despite the name
    __tablename__ = "test_sessions"

    vehicle_id: Mapped[int] = mapped_column(
        ForeignKey("vehicles.id", ondelete="CASCADE"), index=True
    )
    stand_id: Mapped[int | None] = mapped_column(ForeignKey("stands.id", ondelete="SET NULL"))
    technician_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))
    started_at: Mapped[datetime]
    odometer_km: Mapped[int | None]
    # Tyre pressure per wheel position, bar: {"FL": 2.2, ...}.
    tyre_pressures: Mapped[dict[str, Any] | None]
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class Measurement(TenantOwned, Base):
    """One wheel's raw stand recording, kept losslessly as gzip bytes."""

    __tablename__ = "measurements"
    __table_args__ = (
        # An idempotency key belongs to its uploader: another stand's or user's same key
        # is another upload.
        UniqueConstraint("workshop_id", "idempotency_scope", "idempotency_key"),
        # A repeated upload is found by its content's digest, before any blob is read.
        Index("ix_measurements_workshop_sha256", "workshop_id", "sha256"),
    )

    test_session_id: Mapped[int] = mapped_column(
        ForeignKey("test_sessions.id", ondelete="CASCADE"), index=True
    )
    wheel: Mapped[Wheel] = mapped_column(_enum(Wheel, "wheel"))
    # Deferred: listings must not pull megabytes of recordings.
    recording_gz: Mapped[bytes] = mapped_column(LargeBinary, deferred=True)
    filename: Mapped[str] = mapped_column(String(255))
    content_type: Mapped[str] = mapped_column(String(100))
    # SHA-256 of the uncompressed recording as uploaded.
    sha256: Mapped[str] = mapped_column(String(64))
    sample_rate_hz: Mapped[float]
    duration_s: Mapped[float]
    simulated: Mapped[bool]
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    idempotency_key: Mapped[str | None] = mapped_column(String(200))
    # Who the key belongs to, "stand:<id>" or "user:<id>" (see `idempotency_scope`).
    idempotency_scope: Mapped[str | None] = mapped_column(String(32))
    # Hash of the request that used the idempotency key: a replay with another body is a conflict.
    request_hash: Mapped[str | None] = mapped_column(String(64))
    # Who uploaded it; a stand key may read only what its stand uploaded.
    uploaded_by_stand_id: Mapped[int | None] = mapped_column(
        ForeignKey("stands.id", ondelete="SET NULL")
    )
    uploaded_by_user_id: Mapped[int | None] = mapped_column(
        ForeignKey("users.id", ondelete="SET NULL")
    )
    # The technician's note on the test.
    note: Mapped[str | None] = mapped_column(String(NOTE_LENGTH))
    # A void test (declared wrong by an admin) is kept and shown, but judged nowhere.
    voided_at: Mapped[datetime | None]
    void_reason: Mapped[str | None] = mapped_column(String(VOID_REASON_LENGTH))
    voided_by_user_id: Mapped[int | None] = mapped_column(
        ForeignKey("users.id", ondelete="SET NULL")
    )


def idempotency_scope(stand_id: int | None, user_id: int | None) -> str:
    """The uploader an idempotency key is scoped to: the stand key's stand, else the user."""
    return f"stand:{stand_id}" if stand_id is not None else f"user:{user_id}"


class Analysis(TenantOwned, Base):
    """The result of analysing a measurement with one code version; older ones are kept."""

    __tablename__ = "analyses"
    __table_args__ = (
        # At most one current analysis per measurement.
        Index(
            "uq_analyses_current",
            "measurement_id",
            unique=True,
            sqlite_where=text("is_current"),
            postgresql_where=text("is_current"),
        ),
    )

    measurement_id: Mapped[int] = mapped_column(
        ForeignKey("measurements.id", ondelete="CASCADE"), index=True
    )
    result: Mapped[dict[str, Any]]
    code_version: Mapped[str] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    is_current: Mapped[bool]


class Job(TenantOwned, Base):
    """A background job as the API shows it; the queue only carries its id."""

    __tablename__ = "jobs"
    __table_args__ = (CheckConstraint("progress >= 0 AND progress <= 1", name="progress_range"),)

    kind: Mapped[str] = mapped_column(String(64))
    status: Mapped[JobStatus] = mapped_column(_enum(JobStatus, "job_status"))
    progress: Mapped[float] = mapped_column(default=0.0)
    message: Mapped[str | None] = mapped_column(String(JOB_MESSAGE_LENGTH))
    error: Mapped[str | None] = mapped_column(Text)
    # Kept so that a failed job can be retried with the same input.
    payload: Mapped[dict[str, Any]]
    result: Mapped[dict[str, Any] | None]
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    started_at: Mapped[datetime | None]
    finished_at: Mapped[datetime | None]
    attempts: Mapped[int] = mapped_column(default=0)
    # "host:pid" of the worker process running it: the workers of that host queue again
    # the jobs of a process that is gone (killed mid-job), so none stays running forever.
    worker: Mapped[str | None] = mapped_column(String(WORKER_ID_LENGTH))
    # The stand whose key enqueued the job: that key may read it.
    stand_id: Mapped[int | None] = mapped_column(ForeignKey("stands.id", ondelete="SET NULL"))


class SignInFailure(Base):
    """One failed sign-in, counted against the SHA-256 of "account:<email>" or "address:<ip>"
    (what was typed as an email is not stored: it may be a password).

    In the database rather than a server's memory: every replica of the service counts
    the same failures, so a second replica does not double an attacker's attempts.
    """

    __tablename__ = "sign_in_failures"
    __table_args__ = (Index("ix_sign_in_failures_key_at", "key", "at"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    key: Mapped[str] = mapped_column(String(SIGN_IN_KEY_LENGTH))
    at: Mapped[datetime] = mapped_column(index=True)


class DiscrepancyRun(TenantOwned, Base):
    """A comparison of a vehicle's recordings against its model, run as a job."""

    __tablename__ = "discrepancy_runs"

    vehicle_id: Mapped[int] = mapped_column(
        ForeignKey("vehicles.id", ondelete="CASCADE"), index=True
    )
    job_id: Mapped[int | None] = mapped_column(ForeignKey("jobs.id", ondelete="SET NULL"))
    request: Mapped[dict[str, Any]]
    result: Mapped[dict[str, Any] | None]
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
