"""The grading scheme: Phi_min bands, their verdict words and the EGEA limits (public)."""

from __future__ import annotations

from fastapi import APIRouter, Request

from backend.api.language import request_language
from backend.api.schemas import ERROR_RESPONSES
from backend.services.view_models import GradingScheme
from backend.services.views import grading_scheme

router = APIRouter(
    prefix="/api/v1/grading",
    tags=["grading"],
    responses=ERROR_RESPONSES,
)


@router.get("")
def get_grading(request: Request) -> GradingScheme:
    """How results are graded, so that clients draw and word grades as the service does
    (the words in the request's language)."""
    return grading_scheme(request_language(request))
