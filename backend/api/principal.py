"""Who is calling: a user of a workshop, or one of its stands through a stand key."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from backend.i18n import Language

PrincipalRole = Literal["technician", "admin", "stand"]


@dataclass(frozen=True)
class Principal:
    """The caller of a request; repositories are opened for its workshop (and stand)."""

    workshop_id: int
    user_id: int | None
    stand_id: int | None
    role: PrincipalRole
    # The stand key a stand calls with: what a replay link it asks for is bound to.
    stand_key_id: int | None = None
    # A user's token generation: a replay link the user asks for ends with their tokens.
    token_generation: int = 0
    # A user's own language (None: the workshop's) and the workshop's default.
    language: Language | None = None
    workshop_language: Language = "en"

    @property
    def is_user(self) -> bool:
        """Whether a signed-in user (not a stand key) is calling."""
        return self.user_id is not None

    @property
    def is_admin(self) -> bool:
        """Whether the caller is a workshop admin."""
        return self.role == "admin"
