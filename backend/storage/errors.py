"""Errors the repositories raise; the API and the CLI turn them into responses and lines."""

from __future__ import annotations

from backend.diagnostics.errors import CodedError


class StorageError(Exception):
    """Base of the expected storage errors."""


class NotFoundError(StorageError):
    """No such object in this workshop (objects of other workshops are never found)."""

    def __init__(self, resource: str, key: object) -> None:
        super().__init__(f"{resource} {key} not found")
        self.resource = resource


class ConflictError(StorageError, CodedError):
    """The change contradicts what is stored, e.g. a duplicate VIN; code names the reason."""
