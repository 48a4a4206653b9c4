"""Tests of the service: settings, storage, jobs, API and CLI, on SQLite and PostgreSQL."""
