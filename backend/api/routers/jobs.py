"""Background jobs: progress, result or error, and retry of a failed job."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from backend.api.deps import Jobs, SessionDep, require_user
from backend.api.language import LanguageDep
from backend.api.schemas import ERROR_RESPONSES, DbId, JobOut, job_out
from backend.jobs import retry

router = APIRouter(prefix="/api/v1/jobs", tags=["jobs"], responses=ERROR_RESPONSES)


@router.get("/{job_id}")
def get_job(job_id: DbId, jobs: Jobs, language: LanguageDep) -> JobOut:
    """A job's status, progress and outcome (a stand key sees the jobs its uploads started)."""
    return job_out(jobs.get(job_id), language)


@router.post("/{job_id}/retry", status_code=202, dependencies=[Depends(require_user)])
def retry_job(job_id: DbId, jobs: Jobs, session: SessionDep, language: LanguageDep) -> JobOut:
    """Queue a failed job again with the same input (or a job queued for a while, again)."""
    job = retry(jobs, job_id)
    session.commit()
    return job_out(job, language)
