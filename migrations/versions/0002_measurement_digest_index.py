"""Index measurements by (workshop, SHA-256): repeated uploads are found without a scan.

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-12
"""

from collections.abc import Sequence

from alembic import op

revision: str = "0002"
down_revision: str | None = "0001"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_index("ix_measurements_workshop_sha256", "measurements", ["workshop_id", "sha256"])


def downgrade() -> None:
    op.drop_index("ix_measurements_workshop_sha256", table_name="measurements")
