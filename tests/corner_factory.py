"""MacPherson corners of cars that differ from their vehicle file, for tests."""

from __future__ import annotations

from models.vehicle import MacPhersonVehicle, load_macpherson


def changed_vehicle(name: str, **changes: float) -> MacPhersonVehicle:
    """The vehicle file `name` with masses, tyre or strut values changed (another real car)."""
    v = load_macpherson(name)
    update = {}
    for part in ("masses", "tyre", "strut"):
        mine = {k: val for k, val in changes.items() if k in type(getattr(v, part)).model_fields}
        if mine:
            update[part] = getattr(v, part).model_copy(update=mine)
    unknown = set(changes) - {
        k for p in ("masses", "tyre", "strut") for k in type(getattr(v, p)).model_fields
    }
    if unknown:
        raise ValueError(f"not a mass, tyre or strut value: {', '.join(sorted(unknown))}")
    return v.model_copy(update=update)
