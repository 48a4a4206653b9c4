"""Simulated stand tests from the embedded engine."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from backend.api.deps import Models, SessionDep, UserPrincipal, require_user
from backend.api.errors import ApiError, words
from backend.api.language import LanguageDep
from backend.api.schemas import ERROR_RESPONSES
from backend.diagnostics.verdict import in_language
from backend.i18n import DEFAULT_LANGUAGE
from backend.services.simulations import SimulationRequest, run_simulation
from backend.services.uploads import Caller
from backend.services.view_models import SimulationAnswer
from models.vehicle import VehicleModelError

router = APIRouter(
    prefix="/api/v1/simulations",
    tags=["simulations"],
    dependencies=[Depends(require_user)],
    responses=ERROR_RESPONSES,
)


@router.post("")
def simulate(
    body: SimulationRequest,
    principal: UserPrincipal,
    session: SessionDep,
    models: Models,
    language: LanguageDep,
) -> SimulationAnswer:
    """Run the engine for one wheel and analyse it like a test; optionally store it."""
    caller = Caller(principal.workshop_id, principal.user_id, None, models)
    try:
        answer = run_simulation(session, caller, body)
        if language == DEFAULT_LANGUAGE:
            return answer
        return answer.model_copy(update={"result": in_language(answer.result, language)})
    except VehicleModelError as exc:
        raise ApiError(404, "unknown_vehicle_model", exc.reason) from None
    except ValueError as exc:
        raise ApiError(422, "invalid_simulation", words(exc)) from None
