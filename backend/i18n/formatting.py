"""Numbers, dates and times as a reader of each language writes them (Babel's CLDR data)."""

from __future__ import annotations

from datetime import date, datetime
from zoneinfo import ZoneInfo

from babel.dates import format_date as _babel_date
from babel.dates import format_time, get_datetime_format
from babel.numbers import format_decimal as _babel_decimal

from backend.i18n.languages import Language


def format_decimal(value: float, language: Language, digits: int = 1) -> str:
    """`value` with `digits` decimals and the language's decimal sign ("12.5" / "12,5").

    No grouping of thousands: technical values read the same in every language.
    """
    pattern = "0." + "0" * digits if digits > 0 else "0"
    return _babel_decimal(
        value, format=pattern, locale=language, decimal_quantization=True, group_separator=False
    )


def format_datetime(moment: datetime, language: Language, time_zone: str) -> str:
    """A moment in the workshop's time zone, the language's medium date and short time."""
    local = moment.astimezone(ZoneInfo(time_zone))
    day = _babel_date(local, format="medium", locale=language)
    time = format_time(local, format="short", locale=language)
    return get_datetime_format("medium", locale=language).format(time, day)


def format_date(day: date, language: Language) -> str:
    """A calendar date in the language's medium format."""
    return _babel_date(day, format="medium", locale=language)
