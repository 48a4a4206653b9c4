"""The vehicle models the analysis knows (shipped ones and those in SHOCKLAB_MODELS_DIR)."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from backend.api.deps import require_user
from backend.api.errors import ApiError
from backend.api.schemas import ERROR_RESPONSES, VehicleModelOut
from models.vehicle import VehicleModelError, list_vehicles

router = APIRouter(
    prefix="/api/v1/vehicle-models",
    tags=["vehicle models"],
    dependencies=[Depends(require_user)],
    responses=ERROR_RESPONSES,
)


@router.get("")
def list_vehicle_models() -> list[VehicleModelOut]:
    """All usable vehicle models, by name."""
    try:
        models = list_vehicles()
    except VehicleModelError as exc:
        # A broken file in the models directory is the server's problem, not the caller's.
        raise ApiError(500, "vehicle_models_invalid", str(exc)) from None
    return [VehicleModelOut.model_validate(m) for m in models]
