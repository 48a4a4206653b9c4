"""Alembic environment: the database comes from the service settings, never from alembic.ini."""

from __future__ import annotations

from alembic import context
from sqlalchemy import Connection, text

from backend.settings import Settings
from backend.storage.database import make_engine
from backend.storage.migrations import include_name
from backend.storage.models import Base

# Any constant works; it only has to be the same for every process that migrates.
MIGRATION_LOCK_ID = 0x5_40C_1AB


def _configure(**kwargs: object) -> None:
    context.configure(
        target_metadata=Base.metadata,
        include_name=include_name,
        compare_type=True,
        **kwargs,
    )


def run_online(connection: Connection) -> None:
    """Migrate through a live connection."""
    sqlite = connection.dialect.name == "sqlite"
    # SQLite cannot ALTER most things in place: batch mode copies the table. Its DDL is
    # transactional all the same, given the BEGIN IMMEDIATE the engine issues.
    _configure(connection=connection, render_as_batch=sqlite, transactional_ddl=True)
    with context.begin_transaction():
        if connection.dialect.name == "postgresql":
            # Instances starting together: one migrates, the others wait and then find head.
            connection.execute(text("SELECT pg_advisory_xact_lock(:id)"), {"id": MIGRATION_LOCK_ID})
        context.run_migrations()


def main() -> None:
    """Entry point Alembic runs: programmatic (a connection is passed), CLI or offline SQL."""
    given = context.config.attributes.get("connection")
    if given is not None:
        run_online(given)
        return
    url = Settings().database_url
    if context.is_offline_mode():
        _configure(url=url, literal_binds=True, dialect_opts={"paramstyle": "named"})
        with context.begin_transaction():
            context.run_migrations()
        return
    engine = make_engine(url)
    try:
        with engine.connect() as conn:
            run_online(conn)
            conn.commit()
    finally:
        engine.dispose()


main()
