"""The vehicle models the analysis knows (shipped ones and those in SHOCKLAB_MODELS_DIR)."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Query

from backend.api.deps import require_user
from backend.api.errors import ApiError
from backend.api.schemas import ERROR_RESPONSES, CalibrationCurveOut, VehicleModelOut
from models.calibration import calibration_curve
from models.vehicle import VehicleModelError, list_vehicles, load_quarter_car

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


@router.get("/{name}/calibration")
def get_calibration(
    name: str, model: Annotated[Literal["linear", "nonlinear"], Query()] = "nonlinear"
) -> CalibrationCurveOut:
    """The calibration curve Phi_min(theta1) of a vehicle model, with its inversion points."""
    try:
        vehicle = load_quarter_car(name)
    except VehicleModelError as exc:
        raise ApiError(404, "unknown_vehicle_model", str(exc)) from None
    return CalibrationCurveOut.model_validate(calibration_curve(vehicle, model).to_dict())
