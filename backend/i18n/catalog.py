"""Translated words: gettext catalogues per language and a message that renders late.

A `Msg` keeps its English template (the gettext msgid) and its parameters, so a result
stored once can be shown in any language later. Numbers in a template's placeholders
(`{lag_ms:.1f}`) are written with the language's decimal sign.
"""

from __future__ import annotations

import re
import string
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

from babel.support import NullTranslations, Translations

from backend.i18n.formatting import format_decimal
from backend.i18n.languages import DEFAULT_LANGUAGE, Language

LOCALE_DIR = Path(__file__).parent / "locale"
# shocklab: what the service, the CLI and the analysis say; report: the printed PDF.
DOMAINS = ("shocklab", "report")
_FIXED = re.compile(r"^\.(\d+)f$")


@cache
def _translations(language: Language, domain: str) -> NullTranslations:
    if language == DEFAULT_LANGUAGE:
        return NullTranslations()
    return Translations.load(str(LOCALE_DIR), [language], domain)


def N_(msgid: str) -> str:  # noqa: N802 - the gettext convention extraction looks for
    """Mark a string for extraction where it is defined; it is translated where shown."""
    return msgid


def gettext(language: Language, msgid: str, domain: str = "shocklab") -> str:
    """`msgid` in `language` (the English text where the catalogue has no translation)."""
    return _translations(language, domain).gettext(msgid)


def ngettext(
    language: Language, singular: str, plural: str, n: int, domain: str = "shocklab"
) -> str:
    """The singular or the language's plural form for `n` (Polish has three)."""
    return _translations(language, domain).ngettext(singular, plural, n)


class _LocaleFormatter(string.Formatter):
    def __init__(self, language: Language) -> None:
        self.language = language

    def format_field(self, value: Any, format_spec: str) -> str:
        fixed = _FIXED.match(format_spec)
        if isinstance(value, float | int) and not isinstance(value, bool):
            if fixed is not None:
                return format_decimal(value, self.language, int(fixed.group(1)))
            if isinstance(value, float) and not format_spec:
                return format_decimal(value, self.language, 2).rstrip("0").rstrip(",.")
        return super().format_field(value, format_spec)


def render(
    template: str, params: Mapping[str, Any], language: Language, domain: str = "shocklab"
) -> str:
    """The template translated into `language` with its placeholders filled in."""
    return _LocaleFormatter(language).format(gettext(language, template, domain), **params)


@dataclass(frozen=True)
class Msg:
    """A message for a person: an English template (the msgid) and its parameters."""

    template: str
    params: Mapping[str, Any] = field(default_factory=dict)

    def __init__(self, template: str, /, **params: Any) -> None:
        object.__setattr__(self, "template", template)
        object.__setattr__(self, "params", params)

    def render(self, language: Language = DEFAULT_LANGUAGE) -> str:
        """The message in `language`."""
        return render(self.template, self.params, language)

    def __str__(self) -> str:
        return self.render(DEFAULT_LANGUAGE)
