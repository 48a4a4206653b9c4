"""Every error as JSON: {"error": {"code": ..., "message": ..., ...}} with a stable code."""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import DataError, OperationalError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match

from backend.api.storage_health import RETRY_AFTER_S, storage_reason
from backend.diagnostics.errors import CodedError, worded
from backend.i18n import DEFAULT_LANGUAGE, N_, Language, Msg, negotiate, text
from backend.services.capacity import ServiceBusyError
from backend.storage.errors import ConflictError, NotFoundError

log = logging.getLogger(__name__)

# Codes for errors raised by the framework itself (unknown route, wrong method, ...).
STATUS_CODES = {
    400: "bad_request",
    401: "not_authenticated",
    403: "forbidden",
    404: "not_found",
    405: "method_not_allowed",
    408: "request_timeout",
    409: "conflict",
    413: "payload_too_large",
    415: "unsupported_media_type",
    422: "validation_error",
    500: "internal_error",
    503: "not_ready",
}


# The HTTP status of a domain error (a CodedError) by its code. The domain knows nothing of
# HTTP; a code not listed here is 422: the request was understood, its content refused.
DOMAIN_STATUS: dict[str, int] = {
    # The vehicle's assigned model no longer loads: the request is fine, the stored
    # state is not (assign another model).
    "vehicle_model_unavailable": 409,
}


def domain_status(code: str) -> int:
    """The HTTP status of a domain error code."""
    return DOMAIN_STATUS.get(code, 422)


# Starlette's own texts of the framework's errors (`detail`), for the catalogue.
HTTP_PHRASES = (
    N_("Bad Request"),
    N_("Not Found"),
    N_("Method Not Allowed"),
    N_("Unauthorized"),
    N_("Forbidden"),
    N_("Request Timeout"),
    N_("Payload Too Large"),
    N_("Unsupported Media Type"),
)


class ApiError(Exception):
    """An error response: HTTP status, stable code, message and optional extra fields.

    The message is a `Msg` (or a domain error's words), worded in the request's language
    when the response is written; `message` is the English.
    """

    def __init__(
        self,
        status: int,
        code: str,
        message: Msg | str,
        *,
        headers: dict[str, str] | None = None,
        **extra: Any,
    ) -> None:
        english = text(message)
        super().__init__(english)
        self.status = status
        self.code = code
        self.message = english
        self.words = message
        self.headers = headers
        self.extra = extra

    def message_in(self, language: Language) -> str:
        """The message in `language`."""
        return self.message if language == DEFAULT_LANGUAGE else text(self.words, language)


def words(exc: BaseException) -> Msg | str:
    """An exception's message for people: its `words` (a Msg) if it has them, else its text."""
    found = getattr(exc, "words", None)
    return found if isinstance(found, Msg | str) and found else str(exc)


def error_response(
    status: int,
    code: str,
    message: str,
    headers: dict[str, str] | None = None,
    **extra: Any,
) -> JSONResponse:
    """The JSON response of an error."""
    body = {"error": {"code": code, "message": message, **extra}}
    return JSONResponse(body, status_code=status, headers=headers)


LanguageOf = Callable[[Request], Language]


def request_language(request: Request) -> Language:
    """The language the error is worded in: the app's rule (`install_error_handlers`), else
    the Accept-Language header's."""
    language_of: LanguageOf | None = getattr(request.app.state, "error_language", None)
    if language_of is not None:
        return language_of(request)
    return negotiate(request.headers.get("accept-language"))


def _in(request: Request, message: Msg | str) -> str:
    """A message in the request's language."""
    return text(message, request_language(request))


async def _api_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ApiError)
    language = request_language(request)
    message = exc.message_in(language)
    return error_response(exc.status, exc.code, message, exc.headers, **worded(exc.extra, language))


async def _coded(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, CodedError)
    language = request_language(request)
    message = exc.message_in(language)
    return error_response(
        domain_status(exc.code), exc.code, message, **worded(exc.details, language)
    )


def allowed_methods(request: Request) -> str:
    """The methods of every route at the request's path, for a 405's `Allow` (the router
    names only the first route's: GET of a path that also takes POST)."""
    methods: set[str] = set()
    for route in request.app.router.routes:
        match, _ = route.matches({**request.scope, "method": "GET"})
        if match is not Match.NONE:
            methods |= getattr(route, "methods", None) or set()
    return ", ".join(sorted(methods))


async def _http_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    code = STATUS_CODES.get(exc.status_code, "http_error")
    headers = exc.headers
    if exc.status_code == 405:
        headers = {**(headers or {}), "Allow": allowed_methods(request)}
    return error_response(exc.status_code, code, _in(request, str(exc.detail)), headers)


async def _validation_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    # Only the plain parts: "input" and "ctx" may hold bytes or exceptions.
    language = request_language(request)
    details = [
        {"loc": list(e["loc"]), "message": validation_message(e, language), "type": e["type"]}
        for e in exc.errors()
    ]
    first = details[0] if details else {"loc": [], "message": _in(request, "invalid request")}
    where = ".".join(str(p) for p in first["loc"])
    return error_response(
        422,
        "validation_error",
        f"{where}: {first['message']}" if where else first["message"],
        details=details,
    )


async def _not_found(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, NotFoundError)
    return error_response(404, "not_found", exc.message_in(request_language(request)))


async def _conflict(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ConflictError)
    return error_response(409, exc.code, exc.message_in(request_language(request)))


async def _busy(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ServiceBusyError)
    headers = {"Retry-After": str(exc.retry_after_s)}
    message = _in(request, exc.words)
    return error_response(503, "busy", message, headers, retry_after_s=exc.retry_after_s)


async def _unstorable(request: Request, exc: Exception) -> JSONResponse:
    # Nothing was stored: the transaction is rolled back with the session.
    return error_response(
        422,
        "unstorable_value",
        _in(
            request,
            Msg("a value cannot be stored: too long, out of range or with a NUL character"),
        ),
    )


async def _storage_unavailable(request: Request, exc: Exception) -> JSONResponse:
    reason = storage_reason(str(getattr(exc, "orig", None) or exc))
    request.app.state.storage_health.failed(reason)
    log.warning("storage unavailable on %s %s: %s", request.method, request.url.path, exc)
    return error_response(
        503,
        "storage_unavailable",
        _in(
            request,
            Msg(
                "the database cannot take this request now ({reason}); try again shortly",
                reason=reason,
            ),
        ),
        {"Retry-After": str(RETRY_AFTER_S)},
        reason=reason,
        retry_after_s=RETRY_AFTER_S,
    )


async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.error("unhandled error on %s %s", request.method, request.url.path, exc_info=exc)
    return error_response(500, "internal_error", _in(request, Msg("internal server error")))


# Pydantic's words for the commonest request errors, worded again for a German or Polish
# reader (English keeps pydantic's own text); the rest stay pydantic's English.
VALIDATION_WORDS: dict[str, str] = {
    "missing": N_("Field required"),
    "string_too_short": N_("String should have at least {min_length} characters"),
    "string_too_long": N_("String should have at most {max_length} characters"),
    "string_pattern_mismatch": N_("String should match pattern '{pattern}'"),
    "greater_than": N_("Input should be greater than {gt}"),
    "greater_than_equal": N_("Input should be greater than or equal to {ge}"),
    "less_than": N_("Input should be less than {lt}"),
    "less_than_equal": N_("Input should be less than or equal to {le}"),
    "int_parsing": N_("Input should be a valid integer, unable to parse string as an integer"),
    "float_parsing": N_("Input should be a valid number, unable to parse string as a number"),
    "bool_parsing": N_("Input should be a valid boolean, unable to interpret input"),
    "string_type": N_("Input should be a valid string"),
    "int_type": N_("Input should be a valid integer"),
    "json_invalid": N_("JSON decode error"),
    "extra_forbidden": N_("Extra inputs are not permitted"),
    "literal_error": N_("Input should be {expected}"),
    "enum": N_("Input should be {expected}"),
    "model_attributes_type": N_(
        "Input should be a valid dictionary or object to extract fields from"
    ),
}


def validation_message(error: Any, language: Language) -> str:
    """One pydantic error's message in `language` (pydantic's own text in English)."""
    template = VALIDATION_WORDS.get(error["type"])
    if language == DEFAULT_LANGUAGE or template is None:
        return str(error["msg"])
    ctx = {
        k: v if isinstance(v, int | float) else str(v) for k, v in (error.get("ctx") or {}).items()
    }
    try:
        return Msg(template, **ctx).render(language)
    except (KeyError, IndexError, ValueError):
        return str(error["msg"])


def install_error_handlers(app: FastAPI, language_of: LanguageOf | None = None) -> None:
    """Route every error of the app through the JSON error shape, the messages in the
    request's language (`language_of`; backend.api.language.request_language)."""
    app.state.error_language = language_of
    app.add_exception_handler(ApiError, _api_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(NotFoundError, _not_found)
    app.add_exception_handler(ConflictError, _conflict)
    app.add_exception_handler(CodedError, _coded)
    app.add_exception_handler(ServiceBusyError, _busy)
    app.add_exception_handler(DataError, _unstorable)
    app.add_exception_handler(OperationalError, _storage_unavailable)
    app.add_exception_handler(Exception, _unexpected)
