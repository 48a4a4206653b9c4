"""Which language a request is answered in: the header's, the user's or the workshop's."""

from __future__ import annotations

from typing import Literal, get_args

Language = Literal["en", "de", "pl"]
LANGUAGES: tuple[Language, ...] = get_args(Language)
DEFAULT_LANGUAGE: Language = "en"


def parse_language(tag: str | None) -> Language | None:
    """The supported language of a tag such as "de", "de-DE" or "pl_PL", else None."""
    if not tag:
        return None
    primary = tag.strip().replace("_", "-").split("-", 1)[0].lower()
    return primary if primary in LANGUAGES else None  # type: ignore[return-value]


def _accepted(header: str) -> list[tuple[float, int, str]]:
    # RFC 9110 section 12.5.4: comma-separated ranges, each with an optional q weight.
    ranges: list[tuple[float, int, str]] = []
    for position, item in enumerate(header.split(",")):
        tag, _, params = item.strip().partition(";")
        q = 1.0
        for param in params.split(";"):
            name, _, value = param.strip().partition("=")
            if name.strip().lower() == "q":
                try:
                    q = float(value)
                except ValueError:
                    q = 0.0
        if tag and q > 0:
            ranges.append((-q, position, tag))
    return sorted(ranges)


def negotiate(
    accept_language: str | None,
    user: Language | None = None,
    workshop: Language | None = None,
) -> Language:
    """The language to answer in.

    An explicit Accept-Language header speaks for this request (its first supported range
    by weight; "*" and unsupported ones are passed over); without one that names a supported
    language, the user's own choice, then the workshop's default, then English.
    """
    for _, _, tag in _accepted(accept_language or ""):
        language = parse_language(tag)
        if language is not None:
            return language
    return user or workshop or DEFAULT_LANGUAGE
