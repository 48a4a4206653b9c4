"""Errors the repositories raise; the API and the CLI turn them into responses and lines."""

from __future__ import annotations

from backend.diagnostics.errors import CodedError
from backend.i18n import DEFAULT_LANGUAGE, N_, Language, Msg, text

# The resources a NotFoundError names (the repositories' `resource`), for the catalogue.
RESOURCES = (
    N_("user"),
    N_("stand"),
    N_("stand key"),
    N_("vehicle"),
    N_("test session"),
    N_("measurement"),
    N_("analysis"),
    N_("job"),
    N_("discrepancy run"),
    N_("workshop"),
)


class StorageError(Exception):
    """Base of the expected storage errors."""


class NotFoundError(StorageError):
    """No such object in this workshop (objects of other workshops are never found)."""

    def __init__(self, resource: str, key: object) -> None:
        self.words = Msg("{resource} {key} not found", resource=Msg(resource), key=str(key))
        super().__init__(str(self.words))
        self.resource = resource

    def message_in(self, language: Language) -> str:
        """The message in `language`."""
        return str(self) if language == DEFAULT_LANGUAGE else text(self.words, language)


class ConflictError(StorageError, CodedError):
    """The change contradicts what is stored, e.g. a duplicate VIN; code names the reason."""
