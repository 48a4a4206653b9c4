"""Credentials checked before a request body is read: no work for an unknown caller."""

from __future__ import annotations

from starlette.concurrency import run_in_threadpool
from starlette.datastructures import Headers
from starlette.types import ASGIApp, Receive, Scope, Send

from backend.api.deps import PRINCIPAL_STATE, TOKEN_URL, authenticate
from backend.api.errors import ApiError, error_response
from backend.i18n import negotiate
from backend.storage.database import Database


def _has_body(headers: Headers) -> bool:
    return headers.get("content-length", "0") not in ("", "0") or "transfer-encoding" in headers


class CredentialsFirst:
    """ASGI middleware: a request with a body to the API is authenticated from its headers
    first; without valid credentials it is answered 401 and its body never read.

    The principal is left in the request's state, so the endpoint's dependency does not
    look it up again. Sign-in (its body holds the credentials) passes through.
    """

    def __init__(self, app: ASGIApp, database: Database, signing_key: str) -> None:
        self.app = app
        self.database = database
        self.signing_key = signing_key

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Handle one ASGI connection scope."""
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        path: str = scope["path"]
        headers = Headers(scope=scope)
        if not path.startswith("/api/") or path == TOKEN_URL or not _has_body(headers):
            await self.app(scope, receive, send)
            return
        scheme, _, token = headers.get("authorization", "").partition(" ")
        bearer = token.strip() if scheme.lower() == "bearer" and token.strip() else None
        try:
            principal = await run_in_threadpool(
                authenticate, self.database, self.signing_key, bearer, headers.get("x-api-key")
            )
        except ApiError as exc:
            # Connection: close, as the body is never read.
            response = error_response(
                exc.status,
                exc.code,
                exc.message_in(negotiate(headers.get("accept-language"))),
                {**(exc.headers or {}), "Connection": "close"},
            )
            await response(scope, receive, send)
            return
        scope.setdefault("state", {})[PRINCIPAL_STATE] = principal
        await self.app(scope, receive, send)
