"""PostgreSQL: store recordings uncompressed by TOAST (they are gzip already).

pglz would try to compress every 250 kB gzip blob again, spend CPU on each upload and
give nothing back. SQLite has no such setting.

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-12
"""

from collections.abc import Sequence

from alembic import op

revision: str = "0003"
down_revision: str | None = "0002"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    if op.get_bind().dialect.name == "postgresql":
        op.execute("ALTER TABLE measurements ALTER COLUMN recording_gz SET STORAGE EXTERNAL")


def downgrade() -> None:
    if op.get_bind().dialect.name == "postgresql":
        op.execute("ALTER TABLE measurements ALTER COLUMN recording_gz SET STORAGE EXTENDED")
