"""Password changes and resets: argon2 work bounded and outside any write transaction."""

from __future__ import annotations

from sqlalchemy.orm import Session

from backend.services.sign_in import PASSWORD_CHECKS, LoginThrottle, TooManyAttemptsError
from backend.services.workshop_settings import check_language
from backend.storage.credentials import hash_password, verify_password
from backend.storage.models import User
from backend.storage.repositories import UserRepository


class WrongPasswordError(Exception):
    """The current password given to confirm a change is not the user's."""

    def __init__(self) -> None:
        super().__init__("the current password is wrong")


def new_password_hash(password: str) -> str:
    """The argon2 hash of a new password, in one of the bounded password-check slots;
    ValueError if it is too short."""
    with PASSWORD_CHECKS.hold():
        return hash_password(password)


def change_password(
    session: Session,
    throttle: LoginThrottle,
    workshop_id: int,
    user_id: int,
    current: str,
    new: str,
    address: str,
) -> User:
    """Set the signed-in user's new password after checking the current one, throttled as
    sign-ins are; their tokens so far stop working.

    Raises TooManyAttemptsError, WrongPasswordError, ValueError (too short) and
    ServiceBusyError, each before anything is changed.
    """
    users = UserRepository(session, workshop_id)
    account = users.active(user_id)
    email, stored = account.email, account.password_hash
    session.rollback()  # no transaction (on SQLite: no write lock) through the argon2 work
    wait = throttle.retry_after_s(email, address)
    if wait:
        raise TooManyAttemptsError(wait)
    with PASSWORD_CHECKS.hold():
        valid = verify_password(stored, current)
    if not valid:
        throttle.failed(email, address)
        raise WrongPasswordError
    password_hash = new_password_hash(new)
    changed = users.set_password_hash(user_id, password_hash)
    session.commit()
    return changed


def reset_password(session: Session, workshop_id: int, user_id: int, password: str) -> User:
    """An admin's reset of a user's password (e.g. a forgotten one); the user's tokens end.

    The session must not have begun: the password is hashed before the transaction.
    """
    password_hash = new_password_hash(password)
    user = UserRepository(session, workshop_id).set_password_hash(user_id, password_hash)
    session.commit()
    return user


def set_language(session: Session, workshop_id: int, user_id: int, language: str | None) -> User:
    """A user's own language (en, de, pl) or None to follow the workshop's."""
    user = UserRepository(session, workshop_id).active(user_id)
    user.language = None if language is None else check_language(language)
    session.commit()
    return user
