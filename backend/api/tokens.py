"""User access tokens: HS256 JWTs signed with the service's secret key."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import timedelta

import jwt

from backend.storage.types import utcnow

ALGORITHM = "HS256"


@dataclass(frozen=True)
class TokenClaims:
    """What a valid token says."""

    user_id: int
    workshop_id: int


def issue_token(key: str, user_id: int, workshop_id: int, ttl: timedelta) -> str:
    """A signed token for the user, valid for ttl."""
    now = utcnow()
    claims = {"sub": str(user_id), "wid": workshop_id, "iat": now, "exp": now + ttl}
    return jwt.encode(claims, key, algorithm=ALGORITHM)


def read_token(key: str, token: str) -> TokenClaims:
    """The claims of a valid token; raises jwt.ExpiredSignatureError or jwt.InvalidTokenError."""
    claims = jwt.decode(token, key, algorithms=[ALGORITHM], options={"require": ["exp", "sub"]})
    try:
        return TokenClaims(user_id=int(claims["sub"]), workshop_id=int(claims["wid"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise jwt.InvalidTokenError("malformed claims") from exc


REPLAY_PURPOSE = "replay"


def issue_replay_token(key: str, workshop_id: int, measurement_id: int, ttl: timedelta) -> str:
    """A short-lived token that opens one measurement's 3D replay (an iframe sends no header)."""
    now = utcnow()
    claims = {
        "purpose": REPLAY_PURPOSE,
        "mid": measurement_id,
        "wid": workshop_id,
        "iat": now,
        "exp": now + ttl,
    }
    return jwt.encode(claims, key, algorithm=ALGORITHM)


def read_replay_token(key: str, token: str) -> tuple[int, int]:
    """(workshop id, measurement id) of a valid replay token; raises jwt.InvalidTokenError."""
    claims = jwt.decode(token, key, algorithms=[ALGORITHM], options={"require": ["exp", "mid"]})
    if claims.get("purpose") != REPLAY_PURPOSE:
        raise jwt.InvalidTokenError("not a replay token")
    try:
        return int(claims["wid"]), int(claims["mid"])
    except (KeyError, TypeError, ValueError) as exc:
        raise jwt.InvalidTokenError("malformed claims") from exc
