"""The FastAPI application factory."""

from __future__ import annotations

import logging
import os
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import TYPE_CHECKING

from fastapi import FastAPI
from fastapi.routing import APIRoute
from starlette.concurrency import run_in_threadpool

from backend import __version__
from backend.api.access_log import redact_access_log
from backend.api.credentials_first import CredentialsFirst
from backend.api.docs import mount_docs
from backend.api.errors import install_error_handlers
from backend.api.headers import NoSniff
from backend.api.language import ContentLanguage, request_language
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
    workshop,
)
from backend.api.static import mount_dashboard
from backend.api.storage_health import StorageHealth
from backend.jobs.process import WorkerProcesses
from backend.jobs.queue import BackgroundWorker, JobQueue
from backend.services.sign_in import LoginThrottle
from backend.services.warm_up import warm_up
from backend.settings import Settings

if TYPE_CHECKING:
    from backend.rig.live import LiveRig
from backend.storage.database import Database, sqlite_path
from backend.storage.migrations import upgrade

log = logging.getLogger(__name__)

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
    workshop,
)


def _operation_id(route: APIRoute) -> str:
    # The endpoint function's name: stable, readable ids for generated clients.
    return route.name


def _start_rig(settings: Settings) -> LiveRig | None:
    """The live 3D rig on its own port, when configured (viser: loopback or a proxy only)."""
    if not settings.rig_port:
        return None
    from backend.rig.live import start_live_rig

    origins = [settings.dashboard_origin] if settings.dashboard_origin else []
    return start_live_rig(
        host=settings.rig_host,
        port=settings.rig_port,
        models=settings.model_library(),
        allowed_origins=origins,
    )


def _warm_up(app: FastAPI) -> None:
    """Compile the upload path and the friction job's, then let /readyz say ready."""
    try:
        warm_up(friction=True)
    except Exception:  # an upload would meet the same error: report it, do not hide it
        log.exception("the warm-up failed; requests compile on first use")
    finally:
        app.state.warm.set()


def _worker(settings: Settings, queue: JobQueue) -> WorkerProcesses | BackgroundWorker | None:
    """The job worker the server hosts: child processes, threads, or none."""
    if not settings.worker_threads:
        return None
    if settings.worker_process:
        processes = settings.worker_processes or os.cpu_count() or 1
        return WorkerProcesses(settings.as_environment(), settings.worker_threads, processes)
    return BackgroundWorker(queue, settings.worker_threads)


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the app: settings read once, database and job queue wired, routers mounted."""
    settings = settings or Settings()
    settings.ensure_data_dir()
    database = Database(settings.database_url)
    queue = JobQueue(settings, database)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        if settings.migrate_on_start:
            await run_in_threadpool(upgrade, database.engine)
        worker = app.state.worker = _worker(settings, queue)
        if worker is not None:
            worker.start()
        if settings.warm_up:
            threading.Thread(target=_warm_up, args=(app,), name="warm-up", daemon=True).start()
        else:
            app.state.warm.set()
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
        docs_url=None,  # mount_docs serves it without a CDN
        redoc_url=None,
    )
    app.state.settings = settings
    app.state.database = database
    app.state.jobs = queue
    app.state.signing_key = settings.signing_key()
    app.state.login_throttle = LoginThrottle(database)
    app.state.warm = threading.Event()
    sqlite_file = sqlite_path(settings.database_url)
    app.state.storage_health = StorageHealth(None if sqlite_file is None else sqlite_file.parent)
    install_error_handlers(app, request_language)
    redact_access_log()
    app.add_middleware(CredentialsFirst, database=database, signing_key=app.state.signing_key)
    app.add_middleware(
        BodySizeLimit,
        max_bytes=settings.max_upload_bytes,
        idle_timeout_s=settings.body_timeout_s,
    )
    app.add_middleware(NoSniff)
    app.add_middleware(ContentLanguage)
    for module in ROUTERS:
        app.include_router(module.router)
    app.include_router(auth.account_router)
    mount_docs(app)
    if settings.dashboard_dir is not None and settings.dashboard_dir.is_dir():
        mount_dashboard(app, settings.dashboard_dir)
    return app
