"""The language a request is answered in, and the Content-Language header saying it."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any

from fastapi import Depends, Request
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from backend.api.deps import PRINCIPAL_STATE, CurrentPrincipal
from backend.api.principal import Principal
from backend.i18n import Language, negotiate


def _language(state: Mapping[str, Any], accept_language: str | None) -> Language:
    principal = state.get(PRINCIPAL_STATE)
    if isinstance(principal, Principal):
        return negotiate(accept_language, principal.language, principal.workshop_language)
    return negotiate(accept_language)


def request_language(request: Request) -> Language:
    """The Accept-Language header's language, else the caller's own, else the workshop's."""
    return _language(request.scope.get("state", {}), request.headers.get("accept-language"))


def get_language(request: Request, principal: CurrentPrincipal) -> Language:
    """The language of an authenticated request (the caller's choice and workshop known)."""
    return request_language(request)


LanguageDep = Annotated[Language, Depends(get_language)]


class ContentLanguage:
    """ASGI middleware: every response says its language (`Content-Language`) and that it
    depends on `Accept-Language` (`Vary`), so a cache never serves German to a Pole."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Handle one ASGI connection scope."""
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        scope.setdefault("state", {})

        async def send_with_language(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = list(message.get("headers", []))
                accept = next(
                    (v.decode("latin-1") for k, v in scope["headers"] if k == b"accept-language"),
                    None,
                )
                language = _language(scope["state"], accept)
                vary = [i for i, (k, _) in enumerate(headers) if k.lower() == b"vary"]
                if vary:
                    k, v = headers[vary[0]]
                    headers[vary[0]] = (k, v + b", Accept-Language")
                else:
                    headers.append((b"vary", b"Accept-Language"))
                headers.append((b"content-language", language.encode()))
                message["headers"] = headers
            await send(message)

        await self.app(scope, receive, send_with_language)
