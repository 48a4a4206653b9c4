"""Request body size limit, enforced before and while the body is read."""

from __future__ import annotations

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


class BodySizeLimit:
    """ASGI middleware: 413 for a body over max_bytes, without reading the rest of it.

    A declared Content-Length over the limit is refused before any byte is read; a chunked
    or lying body is counted as it streams and cut off at the limit.
    """

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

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
        response_started = False

        async def counting_receive() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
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
        except PayloadTooLargeError as exc:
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
    async def _reject(
        exc: PayloadTooLargeError, scope: Scope, receive: Receive, send: Send
    ) -> None:
        # Connection: close, as the rest of the body is never read.
        response = error_response(
            413, "payload_too_large", str(exc.detail), {"Connection": "close"}
        )
        await response(scope, receive, send)
