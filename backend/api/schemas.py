"""Request and response bodies of the API."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Generic, Literal, TypeVar

from fastapi import Path
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    StringConstraints,
    field_validator,
)

from backend.i18n import Language
from backend.services.view_models import (
    HistoryPoint,
    IsoDateTime,
    JobOut,
    LastVisit,
    SessionRef,
    VehicleSummary,
)
from backend.storage.credentials import PASSWORD_MIN_LENGTH
from backend.storage.models import (
    NOTE_LENGTH,
    STAND_NAME_PATTERN,
    VOID_REASON_LENGTH,
    WORKSHOP_ADDRESS_LENGTH,
    Job,
    Role,
)

T = TypeVar("T")

# Ids and offsets are INTEGER columns (PostgreSQL: 32-bit): a larger number is a 422, not a
# database overflow.
MAX_DB_INT = 2**31 - 1
DbId = Annotated[int, Path(ge=1, le=MAX_DB_INT, description="an id")]


class ErrorDetail(BaseModel):
    """What went wrong: a stable code, a message, sometimes more fields."""

    model_config = ConfigDict(extra="allow")

    code: str
    message: str


class ErrorResponse(BaseModel):
    """The body of every error response."""

    error: ErrorDetail


# Documented on every router; 422 here also replaces FastAPI's own validation error schema.
_ERRORS = (
    (400, "Malformed request body"),
    (401, "Not authenticated"),
    (403, "Not allowed"),
    (404, "Not found"),
    (409, "Conflict"),
    (413, "Request body too large"),
    (422, "Invalid request"),
)
ERROR_RESPONSES: dict[int | str, dict[str, Any]] = {
    status: {"model": ErrorResponse, "description": text} for status, text in _ERRORS
}
# The same for a route whose answer is not JSON (a page): its errors still are.
JSON_ERROR_RESPONSES: dict[int | str, dict[str, Any]] = {
    status: {
        "description": text,
        "content": {"application/json": {"schema": {"$ref": "#/components/schemas/ErrorResponse"}}},
    }
    for status, text in _ERRORS
}


class Page(BaseModel, Generic[T]):
    """A page of a listing with the total count."""

    items: list[T]
    total: int
    limit: int
    offset: int


class TokenResponse(BaseModel):
    """An OAuth2 bearer token."""

    access_token: str
    token_type: str = "bearer"
    expires_in: int = Field(description="seconds")


def _upper(value: Any) -> Any:
    # Before the constraints: a pattern is checked against the text as sent.
    return value.strip().upper() if isinstance(value, str) else value


def _lower(value: Any) -> Any:
    return value.strip().lower() if isinstance(value, str) else value


Text64 = Annotated[str, StringConstraints(strip_whitespace=True, min_length=1, max_length=64)]
# ISO 3779: 17 characters, no I, O or Q.
Vin = Annotated[str, BeforeValidator(_upper), StringConstraints(pattern=r"^[A-HJ-NPR-Z0-9]{17}$")]
Registration = Annotated[
    str, BeforeValidator(_upper), StringConstraints(min_length=1, max_length=16)
]
Year = Annotated[int, Field(ge=1886, le=2100)]


class VehicleCreate(BaseModel):
    """A new vehicle."""

    model_config = ConfigDict(extra="forbid")

    vin: Vin
    registration: Registration | None = None
    make: Text64 | None = None
    model: Text64 | None = None
    year: Year | None = None
    vehicle_model_name: Text64 | None = Field(
        None, description="vehicle model its recordings are analysed with (GET /vehicle-models)"
    )


class VehicleUpdate(BaseModel):
    """Changes to a vehicle: only the fields sent are changed; null clears a field."""

    model_config = ConfigDict(extra="forbid")

    vin: Vin | None = None
    registration: Registration | None = None
    make: Text64 | None = None
    model: Text64 | None = None
    year: Year | None = None
    vehicle_model_name: Text64 | None = None

    @field_validator("vin")
    @classmethod
    def _vin_required(cls, value: str | None) -> str:
        if value is None:
            raise ValueError("a vehicle keeps its VIN: it cannot be cleared")
        return value


class VehicleOut(VehicleSummary):
    """A vehicle."""

    model_config = ConfigDict(from_attributes=True)

    created_at: datetime
    updated_at: datetime


class VehicleListItem(VehicleOut):
    """A vehicle in a listing, with its last test's grade per axle."""

    last_test: LastVisit | None = Field(
        description="the last visit with a result: its axle verdicts and the vehicle verdict"
    )


class VehicleDetail(VehicleOut):
    """A vehicle with its visits and its Phi_min history per wheel."""

    test_sessions: list[SessionRef]
    history: list[HistoryPoint] = Field(
        description="one point per current measurement with its verdict; a joint-play test "
        "(lateral mode) has null phi_min_deg, grade and egea_pass and gives "
        "joint_play_condition and joint_play_warning instead"
    )


class VehicleModelOut(BaseModel):
    """A vehicle model the analysis can use (the fields every kind of model has)."""

    model_config = ConfigDict(from_attributes=True)

    name: str
    kind: str
    description: str
    source: str


class UnusableVehicleModelOut(BaseModel):
    """A vehicle model file that does not load: its name and why (no server paths)."""

    name: str
    reason: str


def job_out(job: Job) -> JobOut:
    """A stored job as the API shows it, its result typed by its kind."""
    return JobOut.model_validate(job, from_attributes=True)


Email = Annotated[
    str,
    BeforeValidator(_lower),
    StringConstraints(max_length=254, pattern=r"^[^@\s]+@[^@\s]+\.[^@\s]+$"),
]


class UserCreate(BaseModel):
    """A new user of the caller's workshop."""

    model_config = ConfigDict(extra="forbid")

    email: Email
    password: Password
    role: Role = Role.technician


Password = Annotated[str, Field(min_length=PASSWORD_MIN_LENGTH, max_length=256)]


class PasswordChange(BaseModel):
    """The signed-in user's new password, confirmed with the current one."""

    model_config = ConfigDict(extra="forbid")

    current_password: Annotated[str, Field(min_length=1, max_length=256)]
    new_password: Password


class PasswordReset(BaseModel):
    """A password an admin sets for a user of the workshop (e.g. a forgotten one)."""

    model_config = ConfigDict(extra="forbid")

    password: Password


class UserOut(BaseModel):
    """A user (never the password hash)."""

    model_config = ConfigDict(from_attributes=True)

    id: int
    email: str
    role: Role
    created_at: datetime
    disabled_at: datetime | None
    language: Language | None = Field(
        description="the user's own language; null follows the workshop's"
    )


class AccountUpdate(BaseModel):
    """Changes to the signed-in user's own settings."""

    model_config = ConfigDict(extra="forbid")

    language: Language | None = Field(
        description="the dashboard's, reports' and messages' language; null: the workshop's"
    )


StandName = Annotated[str, StringConstraints(strip_whitespace=True, pattern=STAND_NAME_PATTERN)]


class StandKeyCreate(BaseModel):
    """A new key for a stand (registered on its first key)."""

    model_config = ConfigDict(extra="forbid")

    stand: StandName = Field(description="the stand's identifier, as in its recordings' stand_id")


class StandKeyOut(BaseModel):
    """A stand key, identified by its prefix (the key itself is never shown again)."""

    id: int
    stand: str
    prefix: str
    created_at: datetime
    revoked_at: datetime | None
    last_used_at: datetime | None


class StandKeyIssued(StandKeyOut):
    """A new stand key, with the key shown this once."""

    key: str


class MeasurementNote(BaseModel):
    """A technician's note on a test; empty or null removes it."""

    note: str | None = Field(max_length=NOTE_LENGTH)


class MeasurementVoid(BaseModel):
    """Why a test is void (it stays stored and visible, but is judged nowhere)."""

    reason: Annotated[
        str, StringConstraints(strip_whitespace=True, min_length=3, max_length=VOID_REASON_LENGTH)
    ]


class LiveRigOut(BaseModel):
    """Where the service's live 3D rig (viser) listens; the dashboard links to it."""

    host: str = Field(
        description="the address it listens on (SHOCKLAB_RIG_HOST); 0.0.0.0 or :: means every "
        "address of the server, loopback means the server's own machine only"
    )
    port: int = Field(description="its port (SHOCKLAB_RIG_PORT)")


class WorkshopOut(BaseModel):
    """A workshop's report settings: what its customer reports print."""

    id: int
    name: str
    display_name: str | None = Field(description="the name on reports (default: name)")
    address: str | None
    time_zone: str = Field(description="IANA time zone of the reports' times")
    language: Language = Field(
        description="the default language of the workshop's users, stands and reports"
    )
    has_logo: bool
    editable: bool = Field(description="whether the caller (an admin) may change these settings")
    live_rig: LiveRigOut | None = Field(
        description="the live 3D rig of this service, null when it is off (SHOCKLAB_RIG_PORT=0)"
    )


class WorkshopUpdate(BaseModel):
    """Changes to the report settings; an empty name or address is removed."""

    display_name: str | None = Field(None, max_length=100)
    address: str | None = Field(None, max_length=WORKSHOP_ADDRESS_LENGTH)
    time_zone: str | None = Field(None, min_length=1, max_length=64)
    language: Language | None = None


class StandOut(BaseModel):
    """A stand with its last self-test (null before one)."""

    model_config = ConfigDict(from_attributes=True)

    id: int
    name: str
    plate_mass_kg: float | None
    force_delay_s: float | None
    calibrated_at: IsoDateTime | None


class StandCalibrationOut(BaseModel):
    """A self-test's result: plate moving mass and force-channel delay with 1-sigma errors."""

    plate_mass_kg: float
    plate_mass_uncertainty_kg: float
    force_delay_s: float
    force_delay_uncertainty_s: float
    static_mass_kg: float = Field(description="rest-period force / g")
    acceleration_source: Literal["accelerometer", "derived"]
    n_cycles: int
    warnings: list[str]


class StandSelfTest(BaseModel):
    """A stand after its self-test, and the self-test's result."""

    stand: StandOut
    calibration: StandCalibrationOut


class CalibrationPoint(BaseModel):
    """One point of a calibration curve: Phi_min at a damping."""

    theta1: float
    damper_scale: float
    in_table: bool = Field(description="one of the vehicle model's damper table settings")
    phi_min_deg: float | None
    f_at_phi_min_hz: float | None
    band_edge: bool


class CalibrationCurveOut(BaseModel):
    """The calibration curve Phi_min(theta1) of a vehicle model, with its inversion points."""

    vehicle: str
    model: Literal["linear", "nonlinear"]
    points: list[CalibrationPoint]
    theta1_at_phi_min_deg: dict[str, float | None] = Field(
        description="theta1 at each grade boundary of Phi_min (deg, as text): null off the curve"
    )


class ReplayLink(BaseModel):
    """A short-lived signed URL of a measurement's 3D replay."""

    url: str
    expires_in: int = Field(description="seconds")


class Liveness(BaseModel):
    """The process answers."""

    status: Literal["ok"]


class Readiness(BaseModel):
    """The database is reachable and at the code's migration."""

    status: Literal["ready"]
    revision: str
