"""Request body limits: size, enforced before and while the body is read, and idle time."""

from __future__ import annotations

import asyncio

from starlette.exceptions import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from backend.api.errors import error_response


class PayloadTooLargeError(HTTPException):
    """The body grew past the limit while it was being read."""

    def __init__(self, max_bytes: int) -> None:
        # Connection: close, as the rest of the body is never read.
        super().__init__(
            413,
            f"request body exceeds {max_bytes // (1024 * 1024)} MB",
            headers={"Connection": "close"},
        )


class BodyTimeoutError(HTTPException):
    """The client sent no more of its body for too long."""

    def __init__(self, idle_s: float) -> None:
        super().__init__(
            408, f"no part of the request body arrived for {idle_s:g} s", {"Connection": "close"}
        )


class BodySizeLimit:
    """ASGI middleware: 413 for a body over max_bytes, without reading the rest of it; 408
    for a body that stalls for idle_timeout_s.

    A declared Content-Length over the limit is refused before any byte is read; a chunked
    or lying body is counted as it streams and cut off at the limit. A stalled body would
    otherwise hold a worker thread and its memory for as long as the client likes.
    """

    def __init__(self, app: ASGIApp, max_bytes: int, idle_timeout_s: float = 30.0) -> None:
        self.app = app
        self.max_bytes = max_bytes
        self.idle_timeout_s = idle_timeout_s

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Handle one ASGI connection scope."""
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        too_large = PayloadTooLargeError(self.max_bytes)
        if self._declared_length(scope) > self.max_bytes:
            await self._reject(too_large, scope, receive, send)
            return
        received = 0
        body_done = False
        response_started = False

        async def counting_receive() -> Message:
            nonlocal received, body_done
            if body_done:  # later calls wait for a disconnect: no time limit
                return await receive()
            try:
                message = await asyncio.wait_for(receive(), self.idle_timeout_s)
            except TimeoutError:
                raise BodyTimeoutError(self.idle_timeout_s) from None
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                body_done = not message.get("more_body", False)
                if received > self.max_bytes:
                    # An HTTPException: FastAPI passes it through body parsing unchanged.
                    raise too_large
            return message

        async def watching_send(message: Message) -> None:
            nonlocal response_started
            response_started = response_started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, counting_receive, watching_send)
        except (PayloadTooLargeError, BodyTimeoutError) as exc:
            if response_started:
                raise
            await self._reject(exc, scope, receive, send)

    @staticmethod
    def _declared_length(scope: Scope) -> int:
        for name, value in scope["headers"]:
            if name == b"content-length":
                try:
                    return int(value)
                except ValueError:
                    return 0  # the server rejects a malformed length itself
        return 0

    @staticmethod
    async def _reject(exc: HTTPException, scope: Scope, receive: Receive, send: Send) -> None:
        # Connection: close, as the rest of the body is never read.
        code = "payload_too_large" if exc.status_code == 413 else "request_timeout"
        response = error_response(exc.status_code, code, str(exc.detail), {"Connection": "close"})
        await response(scope, receive, send)
