"""Liveness and readiness probes (no authentication)."""

from __future__ import annotations

from fastapi import APIRouter, Request
from sqlalchemy.exc import SQLAlchemyError

from backend.api.errors import ApiError
from backend.api.schemas import Liveness, Readiness
from backend.api.storage_health import RETRY_AFTER_S
from backend.i18n import Msg
from backend.storage.database import Database
from backend.storage.migrations import current_revision, head_revision

router = APIRouter(tags=["health"])


@router.get("/healthz")
def healthz() -> Liveness:
    """The process is up and answering."""
    return Liveness(status="ok")


@router.get("/readyz", responses={503: {"description": "Not ready, with the reason"}})
def readyz(request: Request) -> Readiness:
    """Warmed up; the database reachable, its disk not full, its schema the newest."""
    database: Database = request.app.state.database
    try:
        current = current_revision(database.engine)
    except SQLAlchemyError as exc:
        raise ApiError(
            503,
            "database_unreachable",
            Msg(
                "database unreachable: {error}",
                error=type(getattr(exc, "orig", None) or exc).__name__,
            ),
        ) from None
    problem = request.app.state.storage_health.problem()
    if problem is not None:
        raise ApiError(
            503,
            "storage_unavailable",
            Msg("storage not ready: {problem}", problem=problem),
            headers={"Retry-After": str(RETRY_AFTER_S)},
            reason=problem,
        )
    head = head_revision()
    if current != head:
        raise ApiError(
            503,
            "migrations_pending",
            Msg(
                "database schema at {current}, code expects {head}",
                current=current or Msg("no revision"),
                head=head,
            ),
            current=current,
            head=head,
        )
    if not request.app.state.warm.is_set():
        raise ApiError(
            503,
            "warming_up",
            Msg("compiling the analysis before the first upload; ready shortly"),
            headers={"Retry-After": "5"},
        )
    return Readiness(status="ready", revision=head)
