"""Initial schema: workshops, users, stands and keys, vehicles, sessions, measurements, jobs.

Revision ID: 0001
Revises:
Create Date: 2026-12-12
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql
from sqlalchemy.schema import SchemaItem

revision: str = "0001"
down_revision: str | None = None
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

# Plain types, not the models' decorators: a migration must not change when the models do.
TIMESTAMP = sa.DateTime(timezone=True)
JSON_DOC = sa.JSON().with_variant(postgresql.JSONB(), "postgresql")


def _enum(name: str, *values: str) -> sa.Enum:
    return sa.Enum(*values, name=name, native_enum=False, create_constraint=True, length=16)


def _id() -> sa.Column:
    return sa.Column("id", sa.Integer(), nullable=False)


def _workshop_id(table: str) -> list[SchemaItem]:
    return [
        sa.Column("workshop_id", sa.Integer(), nullable=False),
        sa.ForeignKeyConstraint(
            ["workshop_id"], ["workshops.id"], name=op.f(f"fk_{table}_workshop_id_workshops")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f(f"pk_{table}")),
    ]


def _fk(table: str, column: str, target: str, ondelete: str) -> sa.ForeignKeyConstraint:
    return sa.ForeignKeyConstraint(
        [column], [f"{target}.id"], name=op.f(f"fk_{table}_{column}_{target}"), ondelete=ondelete
    )


def _index(table: str, *columns: str) -> None:
    for column in columns:
        op.create_index(op.f(f"ix_{table}_{column}"), table, [column])


def upgrade() -> None:
    """Create every table."""
    op.create_table(
        "workshops",
        _id(),
        sa.Column("name", sa.String(100), nullable=False),
        sa.Column("created_at", TIMESTAMP, nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_workshops")),
        sa.UniqueConstraint("name", name=op.f("uq_workshops_name")),
    )
    op.create_table(
        "stands",
        _id(),
        *_workshop_id("stands"),
        sa.Column("name", sa.String(64), nullable=False),
        sa.Column("plate_mass_kg", sa.Double(), nullable=True),
        sa.Column("force_delay_s", sa.Double(), nullable=True),
        sa.Column("calibrated_at", TIMESTAMP, nullable=True),
        sa.Column("created_at", TIMESTAMP, nullable=False),
        sa.UniqueConstraint("workshop_id", "name", name=op.f("uq_stands_workshop_id_name")),
    )
    _index("stands", "workshop_id")
    op.create_table(
        "users",
        _id(),
        *_workshop_id("users"),
        sa.Column("email", sa.String(254), nullable=False),
        sa.Column("password_hash", sa.String(255), nullable=False),
        sa.Column("role", _enum("role", "technician", "admin"), nullable=False),
        sa.Column("created_at", TIMESTAMP, nullable=False),
        sa.Column("disabled_at", TIMESTAMP, nullable=True),
        sa.UniqueConstraint("email", name=op.f("uq_users_email")),
    )
    _index("users", "workshop_id")
    op.create_table(
        "vehicles",
        _id(),
        *_workshop_id("vehicles"),
        sa.Column("vin", sa.String(17), nullable=False),
        sa.Column("registration", sa.String(16), nullable=True),
        sa.Column("make", sa.String(64), nullable=True),
        sa.Column("model", sa.String(64), nullable=True),
        sa.Column("year", sa.Integer(), nullable=True),
        sa.Column("vehicle_model_name", sa.String(64), nullable=True),
        sa.Column("created_at", TIMESTAMP, nullable=False),
        sa.Column("updated_at", TIMESTAMP, nullable=False),
        sa.UniqueConstraint("workshop_id", "vin", name=op.f("uq_vehicles_workshop_id_vin")),
    )
    _index("vehicles", "workshop_id")
    op.create_table(
        "jobs",
        _id(),
        *_workshop_id("jobs"),
        sa.Column("kind", sa.String(64), nullable=False),
        sa.Column(
            "status", _enum("job_status", "queued", "running", "done", "failed"), nullable=False
        ),
        sa.Column("progress", sa.Double(), nullable=False),
        sa.Column("message", sa.String(500), nullable=True),
        sa.Column("error", sa.Text(), nullable=True),
        sa.Column("payload", JSON_DOC, nullable=False),
        sa.Column("result", JSON_DOC, nullable=True),
        sa.Column("created_at", TIMESTAMP, nullable=False),
        sa.Column("started_at", TIMESTAMP, nullable=True),
        sa.Column("finished_at", TIMESTAMP, nullable=True),
        sa.Column("attempts", sa.Integer(), nullable=False),
        sa.Column("stand_id", sa.Integer(), nullable=True),
        sa.CheckConstraint("progress >= 0 AND progress <= 1", name=op.f("ck_jobs_progress_range")),
        _fk("jobs", "stand_id", "stands", "SET NULL"),
    )
    _index("jobs", "workshop_id")
    op.create_table(
        "stand_keys",
        _id(),
        *_workshop_id("stand_keys"),
        sa.Column("stand_id", sa.Integer(), nullable=False),
        sa.Column("prefix", sa.String(16), nullable=False),
        sa.Column("digest", sa.String(64), nullable=False),
        sa.Column("created_at", TIMESTAMP, nullable=False),
        sa.Column("revoked_at", TIMESTAMP, nullable=True),
        sa.Column("last_used_at", TIMESTAMP, nullable=True),
        _fk("stand_keys", "stand_id", "stands", "CASCADE"),
        sa.UniqueConstraint("digest", name=op.f("uq_stand_keys_digest")),
    )
    _index("stand_keys", "workshop_id", "stand_id", "prefix")
    op.create_table(
        "test_sessions",
        _id(),
        *_workshop_id("test_sessions"),
        sa.Column("vehicle_id", sa.Integer(), nullable=False),
        sa.Column("stand_id", sa.Integer(), nullable=True),
        sa.Column("technician_id", sa.Integer(), nullable=True),
        sa.Column("started_at", TIMESTAMP, nullable=False),
        sa.Column("odometer_km", sa.Integer(), nullable=True),
        sa.Column("tyre_pressures", JSON_DOC, nullable=True),
        sa.Column("created_at", TIMESTAMP, nullable=False),
        _fk("test_sessions", "vehicle_id", "vehicles", "CASCADE"),
        _fk("test_sessions", "stand_id", "stands", "SET NULL"),
        _fk("test_sessions", "technician_id", "users", "SET NULL"),
    )
    _index("test_sessions", "workshop_id", "vehicle_id")
    op.create_table(
        "discrepancy_runs",
        _id(),
        *_workshop_id("discrepancy_runs"),
        sa.Column("vehicle_id", sa.Integer(), nullable=False),
        sa.Column("job_id", sa.Integer(), nullable=True),
        sa.Column("request", JSON_DOC, nullable=False),
        sa.Column("result", JSON_DOC, nullable=True),
        sa.Column("created_at", TIMESTAMP, nullable=False),
        _fk("discrepancy_runs", "vehicle_id", "vehicles", "CASCADE"),
        _fk("discrepancy_runs", "job_id", "jobs", "SET NULL"),
    )
    _index("discrepancy_runs", "workshop_id", "vehicle_id")
    op.create_table(
        "measurements",
        _id(),
        *_workshop_id("measurements"),
        sa.Column("test_session_id", sa.Integer(), nullable=False),
        sa.Column("wheel", _enum("wheel", "FL", "FR", "RL", "RR"), nullable=False),
        sa.Column("recording_gz", sa.LargeBinary(), nullable=False),
        sa.Column("filename", sa.String(255), nullable=False),
        sa.Column("content_type", sa.String(100), nullable=False),
        sa.Column("sha256", sa.String(64), nullable=False),
        sa.Column("sample_rate_hz", sa.Double(), nullable=False),
        sa.Column("duration_s", sa.Double(), nullable=False),
        sa.Column("simulated", sa.Boolean(), nullable=False),
        sa.Column("created_at", TIMESTAMP, nullable=False),
        sa.Column("idempotency_key", sa.String(200), nullable=True),
        sa.Column("request_hash", sa.String(64), nullable=True),
        sa.Column("uploaded_by_stand_id", sa.Integer(), nullable=True),
        sa.Column("uploaded_by_user_id", sa.Integer(), nullable=True),
        _fk("measurements", "test_session_id", "test_sessions", "CASCADE"),
        _fk("measurements", "uploaded_by_stand_id", "stands", "SET NULL"),
        _fk("measurements", "uploaded_by_user_id", "users", "SET NULL"),
        sa.UniqueConstraint(
            "workshop_id",
            "idempotency_key",
            name=op.f("uq_measurements_workshop_id_idempotency_key"),
        ),
    )
    _index("measurements", "workshop_id", "test_session_id")
    op.create_table(
        "analyses",
        _id(),
        *_workshop_id("analyses"),
        sa.Column("measurement_id", sa.Integer(), nullable=False),
        sa.Column("result", JSON_DOC, nullable=False),
        sa.Column("code_version", sa.String(64), nullable=False),
        sa.Column("created_at", TIMESTAMP, nullable=False),
        sa.Column("is_current", sa.Boolean(), nullable=False),
        _fk("analyses", "measurement_id", "measurements", "CASCADE"),
    )
    _index("analyses", "workshop_id", "measurement_id")
    op.create_index(
        "uq_analyses_current",
        "analyses",
        ["measurement_id"],
        unique=True,
        sqlite_where=sa.text("is_current"),
        postgresql_where=sa.text("is_current"),
    )


def downgrade() -> None:
    """Drop every table (their indexes go with them)."""
    for table in (
        "analyses",
        "measurements",
        "discrepancy_runs",
        "test_sessions",
        "stand_keys",
        "jobs",
        "vehicles",
        "users",
        "stands",
        "workshops",
    ):
        op.drop_table(table)
