"""Storage: SQLAlchemy models, the database engine, migrations and tenant-scoped repositories."""
