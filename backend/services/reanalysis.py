"""Re-analysis requests: one pending analysis per measurement, a few per workshop."""

from __future__ import annotations

from sqlalchemy.orm import Session

from backend.i18n import Msg
from backend.jobs import enqueue
from backend.services.view_models import COMPLETE_ANALYSIS, REANALYSIS
from backend.storage.models import Job
from backend.storage.repositories import JobRepository, MeasurementRepository, lock_workshop

# Re-analyses one workshop may have queued or running at once: a burst of requests must
# not fill the queue (each costs seconds of a worker) while other workshops wait.
MAX_PENDING_REANALYSES = 4
# Seconds a refused request is told to wait: about one re-analysis on a loaded machine.
REANALYSIS_RETRY_AFTER_S = 10
_ANALYSES = (COMPLETE_ANALYSIS, REANALYSIS)


class TooManyReanalysesError(Exception):
    """The workshop has MAX_PENDING_REANALYSES re-analyses pending already."""

    retry_after_s = REANALYSIS_RETRY_AFTER_S

    def __init__(self) -> None:
        self.words = Msg(
            "this workshop has {pending} re-analyses pending; try again when one is done",
            pending=MAX_PENDING_REANALYSES,
        )
        super().__init__(str(self.words))


def request_reanalysis(session: Session, workshop_id: int, measurement_id: int) -> Job:
    """Queue a re-analysis of a measurement of the workshop (committed), or answer with the
    job of its analysis already queued or running.

    Raises NotFoundError for an unknown measurement and TooManyReanalysesError; nothing is
    queued then.
    """
    m = MeasurementRepository(session, workshop_id).get(measurement_id)
    lock_workshop(session, workshop_id)  # concurrent requests check and add one at a time
    pending = JobRepository(session, workshop_id).pending(_ANALYSES)
    for job in pending:
        if job.payload.get("measurement_id") == m.id:
            return job
    if sum(job.kind == REANALYSIS for job in pending) >= MAX_PENDING_REANALYSES:
        raise TooManyReanalysesError
    job = enqueue(session, workshop_id, REANALYSIS, {"measurement_id": m.id})
    session.commit()
    return job
