"""Background jobs: kinds registered with @job_kind, run by huey workers, shown from `jobs`."""

from backend.jobs.queue import enqueue, retry
from backend.jobs.registry import JobContext, job_kind

__all__ = ["JobContext", "enqueue", "job_kind", "retry"]
