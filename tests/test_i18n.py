"""The language mechanism: negotiation, locale formatting and complete catalogues."""

from __future__ import annotations

import re
import string
from datetime import UTC, datetime
from pathlib import Path

import pytest
from babel.messages.extract import extract_from_dir
from babel.messages.mofile import read_mo
from babel.messages.pofile import read_po

from backend.i18n import Msg, format_datetime, format_decimal, negotiate, parse_language
from backend.i18n.catalog import LOCALE_DIR

ROOT = Path(__file__).resolve().parents[1]
# The same keywords as `make messages` (Makefile MESSAGE_KEYWORDS).
KEYWORDS = {"N_": None, "Msg": (1,), "gettext": (2,), "ngettext": (2, 3)}
TRANSLATED = ("de", "pl")


def _placeholders(text: str) -> set[str]:
    return {name for _, name, _, _ in string.Formatter().parse(text) if name is not None}


def _extracted(domain: str) -> set[str | tuple[str, str]]:
    """Every marked string of the domain's sources, as `make messages` extracts them."""
    base = ROOT / "backend"
    found: set[str | tuple[str, str]] = set()
    for filename, _, message, _, _ in extract_from_dir(
        str(base), method_map=[("**.py", "python")], keywords=KEYWORDS
    ):
        in_reports = filename.replace("\\", "/").startswith("reports/")
        if in_reports == (domain == "report"):
            found.add(message)
    return found


def _catalogue(language: str, domain: str):
    with (LOCALE_DIR / language / "LC_MESSAGES" / f"{domain}.po").open("rb") as f:
        return read_po(f, locale=language)


@pytest.mark.parametrize(
    ("header", "user", "workshop", "expected"),
    [
        ("de-DE,de;q=0.9,en;q=0.5", None, None, "de"),
        ("fr-FR, pl;q=0.4, de;q=0.3", "en", "de", "pl"),  # the first *supported* by weight
        ("en;q=0.2, de;q=0.8", None, None, "de"),
        ("pl;q=0", "de", None, "de"),  # q=0 means "not this one"
        ("*", "pl", "de", "pl"),
        ("fr, it", None, "pl", "pl"),
        (None, None, "de", "de"),
        (None, None, None, "en"),
        ("PL_pl", None, None, "pl"),
    ],
)
def test_negotiation_prefers_the_header_then_the_user_then_the_workshop(
    header, user, workshop, expected
):
    assert negotiate(header, user, workshop) == expected


def test_unsupported_language_tags_are_not_languages():
    assert parse_language("fr-CA") is None
    assert parse_language("") is None
    assert parse_language("de-AT") == "de"


def test_numbers_carry_each_languages_decimal_sign():
    assert format_decimal(12.75, "en", 1) == "12.8"
    assert format_decimal(12.75, "de", 1) == "12,8"
    assert format_decimal(1234.5, "pl", 1) == "1234,5"  # no thousands grouping in technical values
    assert format_decimal(1234.4, "en", 0) == "1234"


def test_message_placeholders_use_the_languages_decimal_sign():
    message = Msg("lag {lag_ms:.1f} ms at {f_hz:.0f} Hz", lag_ms=2.04, f_hz=12.6)
    assert message.render("en") == "lag 2.0 ms at 13 Hz"
    assert message.render("de") == "lag 2,0 ms at 13 Hz"  # untranslated template: English words
    assert str(message) == message.render("en")


def test_dates_are_local_to_the_workshop_and_in_the_language():
    moment = datetime(2026, 12, 17, 10, 5, tzinfo=UTC)
    assert "11:05" in format_datetime(moment, "de", "Europe/Berlin")
    assert "17.12.2026" in format_datetime(moment, "de", "Europe/Berlin")
    assert "gru" in format_datetime(moment, "pl", "Europe/Warsaw")  # grudzień
    assert "AM" in format_datetime(moment, "en", "Europe/Warsaw")


@pytest.mark.parametrize("domain", ["shocklab", "report"])
@pytest.mark.parametrize("language", TRANSLATED)
def test_every_marked_message_is_translated(domain, language):
    """Fails on a marked string without a translation: run `make messages` and translate it."""
    catalogue = _catalogue(language, domain)
    missing = []
    for message in sorted(_extracted(domain), key=str):
        msgid = message if isinstance(message, str) else message[0]
        entry = catalogue.get(msgid)
        strings = entry.string if entry is not None else None
        forms = strings if isinstance(strings, tuple | list) else (strings,)
        if entry is None or not all(forms):
            missing.append(msgid)
    assert not missing, f"{len(missing)} untranslated in {language}/{domain}.po: {missing[:10]}"


@pytest.mark.parametrize("domain", ["shocklab", "report"])
@pytest.mark.parametrize("language", TRANSLATED)
def test_translations_keep_the_placeholders_of_their_english_text(domain, language):
    wrong = []
    for entry in _catalogue(language, domain):
        if not entry.id:
            continue
        ids = entry.id if isinstance(entry.id, tuple | list) else (entry.id,)
        strings = entry.string if isinstance(entry.string, tuple | list) else (entry.string,)
        expected = set().union(*(_placeholders(i) for i in ids))
        wrong += [entry.id for s in strings if s and _placeholders(s) - expected]
        if not entry.pluralizable:
            wrong += [entry.id for s in strings if s and _placeholders(s) != expected]
    assert not wrong, f"translations with other placeholders: {wrong[:10]}"


@pytest.mark.parametrize("domain", ["shocklab", "report"])
@pytest.mark.parametrize("language", TRANSLATED)
def test_the_shipped_compiled_catalogue_is_the_current_one(domain, language):
    po = _catalogue(language, domain)
    with (LOCALE_DIR / language / "LC_MESSAGES" / f"{domain}.mo").open("rb") as f:
        mo = read_mo(f)
    as_dict = {m.id: m.string for m in po if m.id and m.string and not m.fuzzy}
    shipped = {m.id: m.string for m in mo if m.id}
    assert shipped == as_dict, "the .mo is stale: run make messages"


def test_no_catalogue_has_stale_entries_left_from_removed_code():
    for language in TRANSLATED:
        text = (LOCALE_DIR / language / "LC_MESSAGES" / "shocklab.po").read_text()
        assert not re.search(r"^#~ ", text, re.M), "obsolete entries: run make messages"
