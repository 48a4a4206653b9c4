"""A workshop's report settings: the name, address, logo and time zone its PDFs print."""

from __future__ import annotations

import io
from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

from PIL import Image, UnidentifiedImageError
from sqlalchemy.orm import Session

from backend.i18n import LANGUAGES, parse_language
from backend.storage.errors import NotFoundError
from backend.storage.models import Workshop

LOGO_MAX_BYTES = 512 * 1024
LOGO_MAX_PIXELS = 2000


class SettingsError(ValueError):
    """A setting the service refuses; code names the reason."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code


def workshop(session: Session, workshop_id: int) -> Workshop:
    """The caller's workshop."""
    found = session.get(Workshop, workshop_id)
    if found is None:
        raise NotFoundError("workshop", workshop_id)
    return found


def check_time_zone(name: str) -> str:
    """An IANA time zone name (e.g. Europe/Warsaw), or SettingsError."""
    try:
        ZoneInfo(name)
    except (ZoneInfoNotFoundError, ValueError):
        raise SettingsError(
            "unknown_time_zone", f"{name!r} is not a time zone name such as Europe/Warsaw"
        ) from None
    return name


def check_language(language: str | None) -> str:
    """One of the supported languages (en, de, pl), or SettingsError."""
    known = parse_language(language)
    if known is None or known != language:
        raise SettingsError(
            "unknown_language", f"{language!r} is not one of the languages {', '.join(LANGUAGES)}"
        )
    return known


def update(session: Session, workshop_id: int, **changes: str | None) -> Workshop:
    """Change the settings given (display_name, address, time_zone, language)."""
    w = workshop(session, workshop_id)
    if "time_zone" in changes:
        w.time_zone = check_time_zone(changes.pop("time_zone") or "")
    if "language" in changes:
        w.language = check_language(changes.pop("language"))
    for key, value in changes.items():
        setattr(w, key, (value or "").strip() or None)
    session.commit()
    return w


def set_logo(session: Session, workshop_id: int, data: bytes | None) -> Workshop:
    """Replace the logo by a PNG (None removes it); SettingsError for anything else."""
    w = workshop(session, workshop_id)
    if data is not None:
        if len(data) > LOGO_MAX_BYTES:
            raise SettingsError(
                "logo_too_large", f"the logo must be at most {LOGO_MAX_BYTES // 1024} KB"
            )
        try:
            with Image.open(io.BytesIO(data)) as img:
                fmt, size = img.format, img.size
                img.verify()
        except (UnidentifiedImageError, OSError, SyntaxError):
            raise SettingsError("logo_not_png", "the logo must be a PNG image") from None
        if fmt != "PNG":
            raise SettingsError("logo_not_png", f"the logo must be a PNG image, not {fmt}")
        if max(size) > LOGO_MAX_PIXELS:
            raise SettingsError(
                "logo_too_large", f"the logo must be at most {LOGO_MAX_PIXELS} pixels wide and high"
            )
    w.logo_png = data
    session.commit()
    return w
