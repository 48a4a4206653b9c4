"""The engine's named, switchable physical effects (domain.md section 4)."""

from __future__ import annotations

from enum import StrEnum


class Effect(StrEnum):
    """A physical effect of the non-linear model that can be switched off."""

    SLIDING_FRICTION = "sliding_friction"
    WHEEL_HOP = "wheel_hop"
    DAMPER_POWER_LAW = "damper_power_law"
    PROGRESSIVE_SPRING = "progressive_spring"
    TYRE_NONLINEARITY = "tyre_nonlinearity"
    PLATE_INERTIA = "plate_inertia"


ALL_EFFECTS: frozenset[Effect] = frozenset(Effect)
NO_EFFECTS: frozenset[Effect] = frozenset()


def parse_effects(names: list[str] | tuple[str, ...]) -> frozenset[Effect]:
    """Effect names to a set; an unknown name raises ValueError listing the known ones."""
    out = set()
    for n in names:
        try:
            out.add(Effect(n))
        except ValueError:
            known = ", ".join(e.value for e in Effect)
            raise ValueError(f"unknown effect {n!r} (known: {known})") from None
    return frozenset(out)
