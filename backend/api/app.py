"""The FastAPI application factory."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import TYPE_CHECKING

from fastapi import FastAPI
from fastapi.routing import APIRoute
from starlette.concurrency import run_in_threadpool

from backend import __version__
from backend.api.errors import install_error_handlers
from backend.api.limits import BodySizeLimit
from backend.api.routers import (
    auth,
    discrepancy_runs,
    grading,
    health,
    jobs,
    measurements,
    replay,
    simulations,
    stand_keys,
    stands,
    test_sessions,
    users,
    vehicle_models,
    vehicles,
)
from backend.api.static import mount_dashboard
from backend.jobs.process import WorkerProcess
from backend.jobs.queue import BackgroundWorker, JobQueue
from backend.settings import Settings

if TYPE_CHECKING:
    from backend.rig.live import LiveRig
from backend.storage.database import Database
from backend.storage.migrations import upgrade

ROUTERS = (
    health,
    auth,
    vehicles,
    vehicle_models,
    grading,
    jobs,
    users,
    stand_keys,
    stands,
    measurements,
    test_sessions,
    simulations,
    replay,
    discrepancy_runs,
)


def _operation_id(route: APIRoute) -> str:
    # The endpoint function's name: stable, readable ids for generated clients.
    return route.name


def _start_rig(settings: Settings) -> LiveRig | None:
    """The live 3D rig on its own port, when configured (viser: loopback or a proxy only)."""
    if not settings.rig_port:
        return None
    from backend.rig.live import start_live_rig

    return start_live_rig(host=settings.rig_host, port=settings.rig_port)


def _worker(settings: Settings, queue: JobQueue) -> WorkerProcess | BackgroundWorker | None:
    """The job worker the server hosts: a child process, threads, or none."""
    if not settings.worker_threads:
        return None
    if settings.worker_process:
        return WorkerProcess(settings.as_environment(), settings.worker_threads)
    return BackgroundWorker(queue, settings.worker_threads)


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the app: settings read once, database and job queue wired, routers mounted."""
    settings = settings or Settings()
    database = Database(settings.database_url)
    queue = JobQueue(settings, database)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        if settings.migrate_on_start:
            await run_in_threadpool(upgrade, database.engine)
        worker = app.state.worker = _worker(settings, queue)
        if worker is not None:
            worker.start()
        rig = await run_in_threadpool(_start_rig, settings)
        try:
            yield
        finally:
            if rig is not None:
                await run_in_threadpool(rig.stop)
            if worker is not None:
                await run_in_threadpool(worker.stop)
            queue.close()
            database.dispose()

    app = FastAPI(
        title="ShockLab",
        summary="Shock absorber diagnostics on a vibration test stand",
        version=__version__,
        lifespan=lifespan,
        generate_unique_id_function=_operation_id,
        redoc_url=None,
    )
    app.state.settings = settings
    app.state.database = database
    app.state.jobs = queue
    app.state.signing_key = settings.signing_key()
    install_error_handlers(app)
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_upload_bytes)
    for module in ROUTERS:
        app.include_router(module.router)
    if settings.dashboard_dir is not None and settings.dashboard_dir.is_dir():
        mount_dashboard(app, settings.dashboard_dir)
    return app
