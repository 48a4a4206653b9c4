"""The grading scheme: Phi_min bands, their verdict words and the EGEA limits (public)."""

from __future__ import annotations

from fastapi import APIRouter

from backend.api.schemas import ERROR_RESPONSES
from backend.services.view_models import GradingScheme
from backend.services.views import grading_scheme

router = APIRouter(
    prefix="/api/v1/grading",
    tags=["grading"],
    responses=ERROR_RESPONSES,
)


@router.get("")
def get_grading() -> GradingScheme:
    """How results are graded, so that clients draw and word grades as the service does."""
    return grading_scheme()
