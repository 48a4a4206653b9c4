"""Test sessions: one visit of a vehicle, all its wheels, the axle criteria, the PDF report."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Response

from backend.api.deps import SessionDep, UserPrincipal, require_user
from backend.api.headers import content_disposition
from backend.api.language import LanguageDep
from backend.api.schemas import ERROR_RESPONSES, DbId
from backend.services.reports import session_report
from backend.services.view_models import SessionView
from backend.services.views import session_view

router = APIRouter(
    prefix="/api/v1/test-sessions",
    tags=["test sessions"],
    dependencies=[Depends(require_user)],
    responses=ERROR_RESPONSES,
)


@router.get("/{test_session_id}")
def get_test_session(
    test_session_id: DbId, principal: UserPrincipal, session: SessionDep, language: LanguageDep
) -> SessionView:
    """A visit: every measurement (current, superseded, void), the axles and the verdicts."""
    return session_view(session, principal.workshop_id, test_session_id, language)


@router.get(
    "/{test_session_id}/report.pdf",
    response_class=Response,
    responses={200: {"content": {"application/pdf": {}}, "description": "The report"}},
)
def get_report(
    test_session_id: DbId, principal: UserPrincipal, session: SessionDep, language: LanguageDep
) -> Response:
    """The inspection report of the visit as a PDF."""
    # In the request's language: Accept-Language, else the user's choice, else the workshop's.
    report = session_report(session, principal.workshop_id, test_session_id, language)
    return Response(
        report.pdf,
        media_type="application/pdf",
        headers={"Content-Disposition": content_disposition("inline", report.filename)},
    )
