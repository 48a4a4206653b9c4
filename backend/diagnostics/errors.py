"""The coded error base: a stable code for programs, a message for people, nothing of HTTP."""

from __future__ import annotations

from typing import Any


class CodedError(Exception):
    """An expected error of the domain: `code` is the contract, `message` is for a person.

    `details` (JSON-ready) say where and what; the HTTP and CLI edges show `to_dict()` and
    choose their own status or exit code from the code.
    """

    def __init__(self, code: str, message: str, **details: Any) -> None:
        super().__init__(message)
        self.code = code
        self.message = message
        self.details = details

    def to_dict(self) -> dict[str, Any]:
        """The error as a JSON-ready dict (details after code and message)."""
        return {"code": self.code, "message": self.message, **self.details}
