"""Void tests and notes on measurements; the workshop's report settings.

A void measurement (declared wrong by an admin) is kept but judged nowhere; a note is the
technician's remark on a test. The workshop gets the name, address, logo and time zone its
customer reports print.

Revision ID: 0006
Revises: 0004
Create Date: 2026-12-17
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0006"
down_revision: str | None = "0004"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("measurements") as batch:
        batch.add_column(sa.Column("note", sa.String(2000), nullable=True))
        batch.add_column(sa.Column("voided_at", sa.DateTime(timezone=True), nullable=True))
        batch.add_column(sa.Column("void_reason", sa.String(500), nullable=True))
        batch.add_column(sa.Column("voided_by_user_id", sa.Integer(), nullable=True))
        batch.create_foreign_key(
            "fk_measurements_voided_by_user_id_users",
            "users",
            ["voided_by_user_id"],
            ["id"],
            ondelete="SET NULL",
        )
    with op.batch_alter_table("workshops") as batch:
        batch.add_column(sa.Column("display_name", sa.String(100), nullable=True))
        batch.add_column(sa.Column("address", sa.String(300), nullable=True))
        batch.add_column(
            sa.Column("time_zone", sa.String(64), nullable=False, server_default="Europe/Warsaw")
        )
        batch.add_column(sa.Column("logo_png", sa.LargeBinary(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("workshops") as batch:
        for column in ("logo_png", "time_zone", "address", "display_name"):
            batch.drop_column(column)
    with op.batch_alter_table("measurements") as batch:
        batch.drop_constraint("fk_measurements_voided_by_user_id_users", type_="foreignkey")
        for column in ("voided_by_user_id", "void_reason", "voided_at", "note"):
            batch.drop_column(column)
