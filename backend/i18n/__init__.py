"""The workshop's language: English, German and Polish words for people, codes unchanged.

One mechanism: gettext catalogues (Babel) under `locale/`, compiled `.mo` files shipped with
the package; `make messages` extracts the marked strings, updates and compiles the catalogues.
"""

from backend.i18n.catalog import DOMAINS, N_, Msg, gettext, ngettext, render
from backend.i18n.formatting import format_date, format_datetime, format_decimal
from backend.i18n.languages import DEFAULT_LANGUAGE, LANGUAGES, Language, negotiate, parse_language

__all__ = [
    "DEFAULT_LANGUAGE",
    "DOMAINS",
    "LANGUAGES",
    "N_",
    "Language",
    "Msg",
    "format_date",
    "format_datetime",
    "format_decimal",
    "gettext",
    "negotiate",
    "ngettext",
    "parse_language",
    "render",
]
