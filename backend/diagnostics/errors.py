"""The coded error base: a stable code for programs, a message for people, nothing of HTTP."""

from __future__ import annotations

from typing import Any

from backend.i18n import DEFAULT_LANGUAGE, Language, Msg, text


class CodedError(Exception):
    """An expected error of the domain: `code` is the contract, `message` is for a person.

    `details` (JSON-ready) say where and what; the HTTP and CLI edges show `to_dict()` and
    choose their own status or exit code from the code. The message is given as a `Msg`
    (`words`), so an edge can word it in its reader's language; `message` is the English.
    """

    def __init__(self, code: str, message: Msg | str, **details: Any) -> None:
        english = text(message)
        super().__init__(english)
        self.code = code
        self.message = english
        self.words = message
        self.details = details

    def message_in(self, language: Language) -> str:
        """The message in `language`."""
        return self.message if language == DEFAULT_LANGUAGE else text(self.words, language)

    def to_dict(self, language: Language = DEFAULT_LANGUAGE) -> dict[str, Any]:
        """The error as a JSON-ready dict (details after code and message, a message among
        them worded in `language` too)."""
        return {
            "code": self.code,
            "message": self.message_in(language),
            **worded(self.details, language),
        }

    def as_detail(self) -> dict[str, Any]:
        """The error as another error's `detail`: `to_dict()` with its message still a Msg,
        so the edge that shows the outer error words the inner one in the same language."""
        return {"code": self.code, "message": self.words, **self.details}


def worded(value: Any, language: Language = DEFAULT_LANGUAGE) -> Any:
    """`value` with every Msg in it (in dicts and lists too) worded in `language`."""
    if isinstance(value, Msg):
        return value.render(language)
    if isinstance(value, dict):
        return {k: worded(v, language) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [worded(v, language) for v in value]
    return value
