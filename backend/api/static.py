"""The built dashboard (frontend/dist) served at /, with the single-page app's fallback.

The dashboard is installed as the router's *default* handler, the one Starlette calls
only when no route matched at all. So it can never shadow an API route, whichever order
routers are added in; and paths that belong to the service (/api, /docs, ...) keep their
JSON 404 even when nothing answers them.
"""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from starlette.exceptions import HTTPException
from starlette.responses import FileResponse, Response
from starlette.routing import get_route_path
from starlette.staticfiles import StaticFiles
from starlette.types import ASGIApp, Receive, Scope, Send

# Paths of the service itself: never answered with the dashboard.
RESERVED_PREFIXES = ("/api", "/docs", "/redoc", "/openapi.json", "/healthz", "/readyz", "/replay")

# Vite's content-hashed bundles: a missing one is a 404, never the app's HTML.
ASSETS_PREFIX = "/assets/"

# The dashboard loads nothing from elsewhere; it frames only the service's own replay page.
CONTENT_SECURITY_POLICY = (
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data: blob:; connect-src 'self'; frame-src 'self'; "
    "object-src 'none'; base-uri 'self'; form-action 'self'; frame-ancestors 'self'"
)

_IMMUTABLE = "public, max-age=31536000, immutable"


def is_reserved(path: str) -> bool:
    """Whether a path belongs to the service (API, docs, probes, replay pages)."""
    return any(path == p or path.startswith(p + "/") for p in RESERVED_PREFIXES)


class DashboardApp:
    """Files of the built dashboard, and index.html for every other page path."""

    def __init__(self, dist_dir: Path, fallback: ASGIApp) -> None:
        self.dist_dir = dist_dir
        self.index = dist_dir / "index.html"
        self.files = StaticFiles(directory=dist_dir)
        self.fallback = fallback

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        path = get_route_path(scope) if scope["type"] == "http" else ""
        if (
            scope["type"] != "http"
            or scope["method"] not in ("GET", "HEAD")
            or is_reserved(path)
            or not self.index.is_file()
        ):
            await self.fallback(scope, receive, send)
            return
        response = await self._file(scope, path)
        if response is None:
            if path.startswith(ASSETS_PREFIX):
                await self.fallback(scope, receive, send)
                return
            response = self._index()
        await response(scope, receive, send)

    async def _file(self, scope: Scope, path: str) -> Response | None:
        if path in ("", "/") or path.endswith("/"):
            return None
        try:
            response = await self.files.get_response(self.files.get_path(scope), scope)
        except HTTPException:
            return None
        if response.status_code == 404:
            return None
        if path.startswith(ASSETS_PREFIX):
            response.headers["Cache-Control"] = _IMMUTABLE
        else:
            response.headers["Cache-Control"] = "no-cache"
        response.headers["X-Content-Type-Options"] = "nosniff"
        if path == "/index.html":
            response.headers["Content-Security-Policy"] = CONTENT_SECURITY_POLICY
        return response

    def _index(self) -> Response:
        # Revalidated on every load: a new build's bundles are found at once.
        return FileResponse(
            self.index,
            media_type="text/html",
            headers={
                "Cache-Control": "no-cache",
                "Content-Security-Policy": CONTENT_SECURITY_POLICY,
                "X-Content-Type-Options": "nosniff",
                "Referrer-Policy": "same-origin",
            },
        )


def mount_dashboard(app: FastAPI, dist_dir: Path | str) -> None:
    """Serve the built dashboard in `dist_dir` at / (deep links get index.html).

    Routes of the app, added before or after this call, always take precedence.
    """
    dist = Path(dist_dir).resolve()
    if not dist.is_dir():
        raise FileNotFoundError(f"dashboard directory {dist} does not exist")
    app.router.default = DashboardApp(dist, app.router.default)
