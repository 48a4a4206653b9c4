"""The report's words and numbers in the reader's language (gettext domain `report`).

`gettext` and `ngettext` here take the language first and the msgid second, like
`backend.i18n`'s, so `make messages` extracts them (keywords gettext:2, ngettext:2,3)
into the `report` catalogues. Numbers are written with the language's decimal sign, the
true minus sign U+2212, and a no-break space before a unit (the degree sign is attached):
docs/glossary.md, "Conventions".
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from datetime import datetime
from zoneinfo import ZoneInfo

from backend.i18n import DEFAULT_LANGUAGE, Language, Msg, format_date, format_datetime
from backend.i18n import catalog as _catalog
from backend.i18n import format_decimal as _format_decimal

DOMAIN = "report"
NBSP = "\u00a0"
MINUS = "\u2212"
DASH = "–"  # what the dashboard shows for a missing value


def gettext(language: Language, msgid: str) -> str:
    """A report msgid in `language` (English where the catalogue has none)."""
    return _catalog.gettext(language, msgid, DOMAIN)


def ngettext(language: Language, singular: str, plural: str, n: int) -> str:
    """The singular or the language's plural form of a report message for `n`."""
    return _catalog.ngettext(language, singular, plural, n, DOMAIN)


def in_context(text: str) -> str:
    """A message whose msgid names its context before a bar ("EGEA|fail"), without it.

    The English text is the msgid, so the context is cut off here; a translation has none
    (glib's Q_ convention: one English word, two meanings, two msgids).
    """
    return text.rsplit("|", 1)[-1]


def say(language: Language, text: object) -> str:
    """A word of the analysis (a verdict's headline, a check's message) in `language`.

    The analysis gives a `Msg` (or anything with `render(language)`, or a stored
    {"template": ..., "params": ...}) where it has been translated, else English text.
    """
    if text is None:
        return ""
    if isinstance(text, Msg) or callable(getattr(text, "render", None)):
        return str(text.render(language))  # type: ignore[attr-defined]
    if isinstance(text, Mapping) and isinstance(text.get("template"), str):
        return _catalog.render(text["template"], text.get("params") or {}, language)
    return str(text)


def number(x: float, language: Language, digits: int = 1) -> str:
    """`x` with `digits` decimals, the language's decimal sign and a true minus sign."""
    return _format_decimal(x, language, digits).replace("-", MINUS)


def unit(x: float | None, symbol: str, language: Language, digits: int = 1) -> str:
    """`x` and its unit: "24.4°" (attached), "13,9 Hz", "30 %" (no-break space)."""
    if x is None:
        return DASH
    sep = "" if symbol == "°" else NBSP
    return f"{number(x, language, digits)}{sep}{symbol}"


def degrees(x: float | None, language: Language, digits: int = 1) -> str:
    """An angle with the degree sign attached ("24,4°"), or the dash when missing."""
    return unit(x, "°", language, digits)


def percent(fraction: float, language: Language) -> str:
    """A probability 0..1 as a whole percentage: "95 %"."""
    return unit(100.0 * fraction, "%", language, 0)


def grouped(x: float, language: Language) -> str:
    """A whole number grouped by thousands with a no-break space ("123 456"): a distance
    on a car's odometer reads the same in the three languages (the SI and DIN 5008 group
    with a space; a point beside decimal commas is misread)."""
    return f"{round(x):,d}".replace(",", NBSP).replace("-", MINUS)


def listing(items: Iterable[str], language: Language) -> str:
    """Items of a list that hold numbers: "; " where the decimal sign is a comma."""
    return ("; " if language in ("de", "pl") else ", ").join(items)


def moment(at: datetime, language: Language, time_zone: str) -> str:
    """A date and time in the workshop's time zone.

    English keeps the report's ISO form "2026-12-12 11:15" (CLDR's `en` is US English,
    with AM/PM, which a European workshop's English report does not print); German and
    Polish write CLDR's medium date and short time ("12.12.2026, 11:15", "12 gru 2026, 11:15").
    """
    if language == DEFAULT_LANGUAGE:
        return f"{local_time(at, time_zone):%Y-%m-%d %H:%M}"
    return format_datetime(at, language, time_zone)


def day(at: datetime, language: Language, time_zone: str) -> str:
    """The local calendar date of a moment ("2026-06-01", "01.06.2026", "1 cze 2026")."""
    local = local_time(at, time_zone)
    if language == DEFAULT_LANGUAGE:
        return f"{local:%Y-%m-%d}"
    return format_date(local.date(), language)


def local_time(at: datetime, tz: str) -> datetime:
    """A stored UTC time in the workshop's time zone."""
    return at.astimezone(ZoneInfo(tz))
