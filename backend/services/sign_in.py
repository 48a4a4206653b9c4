"""Password sign-in with throttling: failed attempts per account and per client address."""

from __future__ import annotations

import hashlib
import math
from datetime import timedelta

from sqlalchemy.orm import Session

from backend.i18n import N_, Msg
from backend.services.capacity import Slots
from backend.storage.credentials import verify_password
from backend.storage.database import Database
from backend.storage.models import User
from backend.storage.repositories import (
    add_sign_in_failure,
    forget_sign_in_failures,
    sign_in_failure_times,
    users_for_login,
)
from backend.storage.types import utcnow

MAX_FAILURES = 10
WINDOW_S = 15 * 60.0
# An argon2 check costs 64 MiB and about 0.4 s of a core: two at once, one per core.
PASSWORD_CHECKS = Slots(2, wait_s=30.0, what=N_("sign-ins"))


class TooManyAttemptsError(Exception):
    """Sign-in refused without checking the password: too many recent failures."""

    def __init__(self, retry_after_s: int) -> None:
        self.words = Msg(
            "too many failed sign-ins; try again in {retry_after_s} s", retry_after_s=retry_after_s
        )
        super().__init__(str(self.words))
        self.retry_after_s = retry_after_s


def _key(kind: str, value: str) -> str:
    return hashlib.sha256(f"{kind}:{value}".encode()).hexdigest()


class LoginThrottle:
    """Failed sign-ins in a sliding window, per account and per client address.

    Counted in the database, in short sessions of their own: every replica of the service
    sees the same failures (a second replica must not double an attacker's attempts), and
    a failure is counted even when the request's own session is a read-only one.
    """

    def __init__(self, database: Database) -> None:
        self._database = database

    def retry_after_s(self, account: str, address: str) -> int:
        """Seconds until this account may try again from this address (0: now)."""
        now = utcnow()
        since = now - timedelta(seconds=WINDOW_S)
        with self._database.read_session() as session:
            recent = [
                sign_in_failure_times(session, key, since)
                for key in (_key("account", account), _key("address", address))
            ]
        waits = [
            WINDOW_S - (now - times[-MAX_FAILURES]).total_seconds()
            for times in recent
            if len(times) >= MAX_FAILURES
        ]
        return math.ceil(max(waits)) if waits else 0

    def failed(self, account: str, address: str) -> None:
        """Count one failed attempt against the account and the address."""
        now = utcnow()
        with self._database.session() as session:
            forget_sign_in_failures(session, None, now - timedelta(seconds=WINDOW_S))
            add_sign_in_failure(session, (_key("account", account), _key("address", address)), now)
            session.commit()

    def succeeded(self, account: str) -> None:
        """Forget the account's failures (the address's stay: it may try many accounts)."""
        now = utcnow()
        with self._database.session() as session:
            forget_sign_in_failures(
                session, _key("account", account), now - timedelta(seconds=WINDOW_S)
            )
            session.commit()


class AmbiguousAccountError(Exception):
    """The email and password open accounts in several workshops: the caller must name one."""

    def __init__(self) -> None:
        self.words = Msg(
            "this email and password open accounts in several workshops: give the workshop's "
            "name in the `workshop` field"
        )
        super().__init__(str(self.words))


def sign_in(
    session: Session,
    throttle: LoginThrottle,
    email: str,
    password: str,
    address: str,
    workshop: str | None = None,
) -> User | None:
    """The active user with that email and password (in `workshop` when named), None for
    wrong credentials.

    Raises TooManyAttemptsError before any password check once the account or the
    address failed MAX_FAILURES times in WINDOW_S, ServiceBusyError when every
    password-check slot stays taken, and AmbiguousAccountError when the password is right
    for the email in several workshops and none was named.
    """
    account = email.strip().lower()
    wait = throttle.retry_after_s(account, address)
    if wait:
        raise TooManyAttemptsError(wait)
    candidates = users_for_login(session, account, workshop)
    with PASSWORD_CHECKS.hold():
        # Verified even for an unknown email, so that the answer takes as long either way.
        matches = [u for u in candidates if verify_password(u.password_hash, password)]
        if not candidates:
            verify_password(None, password)
    if not matches:
        throttle.failed(account, address)
        return None
    if len(matches) > 1:
        raise AmbiguousAccountError
    throttle.succeeded(account)
    return matches[0]
