"""Password hashes (argon2) and stand API keys (random, stored as SHA-256 digests)."""

from __future__ import annotations

import hashlib
import secrets

from argon2 import PasswordHasher
from argon2.exceptions import InvalidHashError, VerificationError

PASSWORD_MIN_LENGTH = 10
STAND_KEY_PREFIX = "slk_"
# Characters of a key kept in clear to tell keys apart: the prefix and 8 random ones.
STAND_KEY_SHOWN = len(STAND_KEY_PREFIX) + 8

_hasher = PasswordHasher()
# Verified against when the email is unknown, so both cases take the same time.
_DUMMY_HASH = _hasher.hash(secrets.token_urlsafe(16))


def hash_password(password: str) -> str:
    """An argon2id hash of the password; ValueError if it is too short."""
    if len(password) < PASSWORD_MIN_LENGTH:
        raise ValueError(f"a password needs at least {PASSWORD_MIN_LENGTH} characters")
    return _hasher.hash(password)


def verify_password(password_hash: str | None, password: str) -> bool:
    """Whether the password matches the hash; None (no such user) costs a verification too."""
    try:
        return _hasher.verify(password_hash or _DUMMY_HASH, password) and password_hash is not None
    except (VerificationError, InvalidHashError):
        return False


def new_stand_key() -> str:
    """A new random stand key with its recognisable prefix."""
    return STAND_KEY_PREFIX + secrets.token_urlsafe(32)


def stand_key_digest(key: str) -> str:
    """The SHA-256 hex digest a key is stored and looked up by."""
    return hashlib.sha256(key.encode("utf-8")).hexdigest()


def looks_like_stand_key(key: str) -> bool:
    """Whether the text has the shape of a stand key (cheap check before a lookup)."""
    return key.startswith(STAND_KEY_PREFIX) and 20 <= len(key) <= 100
