"""What every service's app puts in front of its routes: `guard(app, settings)`.

* The bearer token (`PIGI_API_TOKEN`, `GuardSettings.api_token`): when set, every
  request but the probes `/healthz` and `/readyz` needs `Authorization: Bearer <token>`,
  else 401. `/metrics`, `/docs` and `/openapi.json` need it too (Prometheus sends it with
  `authorization: credentials`); probes stay open for orchestrators' health checks. An
  app may open more paths: the planner's dashboard page and its static files (which hold
  no data; the page's own requests send the token).
* A request body over `max_body_bytes` is a 413, read no further than the limit.
* Error bodies are JSON that always encodes: a refused input holding NaN, infinities,
  bytes or lone surrogates is echoed only as safe text, so a 422 never becomes a 500; an
  unexpected exception is a JSON 500 that does not echo the exception.
"""

from __future__ import annotations

import hmac
import math
from typing import Annotated, Any

from fastapi import FastAPI
from fastapi.exceptions import RequestValidationError
from pydantic import AliasChoices, BeforeValidator, Field, SecretStr
from pydantic_settings import BaseSettings
from starlette.datastructures import Headers
from starlette.exceptions import HTTPException
from starlette.requests import Request
from starlette.responses import JSONResponse, Response
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from services.auth import TOKEN_ENV

OPEN_PATHS = frozenset({"/healthz", "/readyz"})
DEFAULT_MAX_BODY_BYTES = 4 * 1024 * 1024
MAX_ERRORS = 20  # validation errors listed in a 422 (their total is `error_count`)
MAX_TEXT = 1000  # characters of any one string in an error body
MAX_INPUT_TEXT = 100  # ... of an offending input echoed back


def _empty_is_none(value: Any) -> Any:
    return None if value == "" else value  # compose passes an unset variable as ""


class GuardSettings(BaseSettings):
    """The settings every service shares; a service's env prefix applies to
    `max_body_bytes` (`PIGI_PLANNER_MAX_BODY_BYTES`, ...), the token is one variable."""

    api_token: Annotated[SecretStr | None, BeforeValidator(_empty_is_none)] = Field(
        None, validation_alias=AliasChoices("api_token", TOKEN_ENV)
    )
    max_body_bytes: int = Field(DEFAULT_MAX_BODY_BYTES, ge=1)

    def token(self) -> str | None:
        return self.api_token.get_secret_value() if self.api_token else None


def guard(
    app: FastAPI,
    settings: GuardSettings,
    open_paths: frozenset[str] = frozenset(),
    open_prefixes: tuple[str, ...] = (),
) -> None:
    """Install the token check (outermost), the body limit and the error handlers.
    `open_paths` and `open_prefixes` (a prefix opens itself and everything below it) need
    no token, beside the probes."""
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    if settings.token():
        app.add_middleware(
            BearerToken,
            token=settings.token(),
            open_paths=OPEN_PATHS | open_paths,
            open_prefixes=open_prefixes,
        )
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(HTTPException, _http_error)
    app.add_exception_handler(Exception, _internal_error)
    _document_refusals(app)


def _document_refusals(app: FastAPI) -> None:
    """The OpenAPI's 422 says what the services send: pydantic's errors (with their
    `error_count`), or one line naming the field or the limit (a service's own check)."""
    generate = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema:
            return app.openapi_schema
        schema = generate()
        refusal = schema.get("components", {}).get("schemas", {}).get("HTTPValidationError")
        if refusal is not None:
            errors = refusal["properties"]["detail"]
            refusal["properties"] = {
                "detail": {"title": "Detail", "anyOf": [errors, {"type": "string"}]},
                "error_count": {"title": "Error Count", "type": "integer"},
            }
        return schema

    app.openapi = openapi


# --- safe JSON -------------------------------------------------------------------------


def _text(value: str, limit: int = MAX_TEXT) -> str:
    """`value` as text that encodes as UTF-8 (lone surrogates escaped), at most `limit`."""
    text = value.encode("utf-8", "backslashreplace").decode("utf-8")
    return text if len(text) <= limit else text[: limit - 3] + "..."


def jsonable(value: Any, depth: int = 0) -> Any:
    """`value` as plain JSON data that `json.dumps(allow_nan=False)` always encodes."""
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, int):
        return value if abs(value) < 2**63 else f"<an integer of {value.bit_length()} bits>"
    if isinstance(value, float):
        return value if math.isfinite(value) else repr(value)
    if isinstance(value, str):
        return _text(value)
    if isinstance(value, bytes | bytearray):
        return _text(bytes(value).decode("utf-8", "backslashreplace"))
    if depth < 4 and isinstance(value, list | tuple):
        return [jsonable(v, depth + 1) for v in value[:MAX_ERRORS]]
    if depth < 4 and isinstance(value, dict):
        items = list(value.items())[:MAX_ERRORS]
        return {_text(str(k), MAX_INPUT_TEXT): jsonable(v, depth + 1) for k, v in items}
    return _text(repr(value), MAX_INPUT_TEXT)


def _echo(value: Any) -> Any:
    """An offending input worth echoing: a scalar, as safe JSON; containers are not."""
    if isinstance(value, str | bytes | bytearray):
        return _text(jsonable(value), MAX_INPUT_TEXT)
    return jsonable(value)


def _error(error: dict) -> dict:
    out = {
        "type": _text(str(error.get("type", "")), MAX_INPUT_TEXT),
        "loc": [jsonable(part) for part in error.get("loc", ())],
        "msg": _text(str(error.get("msg", ""))),
    }
    value = error.get("input")
    if value is None or isinstance(value, bool | int | float | str | bytes | bytearray):
        out["input"] = _echo(value)
    return out


def error_response(status: int, detail: Any, headers: dict[str, str] | None = None) -> Response:
    return JSONResponse({"detail": jsonable(detail)}, status_code=status, headers=headers)


async def _validation_error(request: Request, exc: RequestValidationError) -> Response:
    errors = exc.errors()
    body = {"detail": [_error(e) for e in errors[:MAX_ERRORS]], "error_count": len(errors)}
    return JSONResponse(body, status_code=422)


async def _http_error(request: Request, exc: HTTPException) -> Response:
    if exc.status_code in (204, 304) or exc.status_code < 200:
        return Response(status_code=exc.status_code, headers=exc.headers)
    return error_response(exc.status_code, exc.detail, exc.headers)


async def _internal_error(request: Request, exc: Exception) -> Response:
    return error_response(500, f"internal error ({type(exc).__name__}); see the service's log")


# --- middleware ------------------------------------------------------------------------


class BearerToken:
    """Refuses (401) any request but the open paths (the probes, and any an app adds)
    without `Authorization: Bearer <token>`."""

    def __init__(
        self,
        app: ASGIApp,
        token: str,
        open_paths: frozenset[str] = OPEN_PATHS,
        open_prefixes: tuple[str, ...] = (),
    ) -> None:
        self.app = app
        self.expected = token.encode()
        self.open_paths = open_paths
        self.open_prefixes = tuple(p.rstrip("/") for p in open_prefixes)

    def _open(self, path: str) -> bool:
        if path in self.open_paths:
            return True
        if ".." in path.split("/"):  # an open prefix never opens a way out of itself
            return False
        return any(path == p or path.startswith(p + "/") for p in self.open_prefixes)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or self._open(scope["path"]):
            return await self.app(scope, receive, send)
        scheme, _, given = Headers(scope=scope).get("authorization", "").partition(" ")
        if scheme.lower() != "bearer" or not given.strip():
            problem = f"missing bearer token: send 'Authorization: Bearer <{TOKEN_ENV}>'"
        elif not hmac.compare_digest(given.strip().encode(), self.expected):
            problem = "wrong bearer token"
        else:
            return await self.app(scope, receive, send)
        response = error_response(401, problem, {"WWW-Authenticate": "Bearer"})
        await response(scope, receive, send)


class BodyLimit:
    """Refuses (413) a request whose body is over `max_bytes`: by its Content-Length at
    once, else (chunked) as soon as what arrived passes the limit. The body read is
    handed on to the app unchanged."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    def _too_large(self) -> Response:
        return error_response(413, f"request body over the limit max_body_bytes={self.max_bytes}")

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        declared = Headers(scope=scope).get("content-length")
        if declared is not None:
            if not declared.strip().isdigit():
                return await error_response(400, "Content-Length is not a number")(
                    scope, receive, send
                )
            if int(declared) > self.max_bytes:
                return await self._too_large()(scope, receive, send)
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] != "http.request":  # the client went away
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_bytes:
                return await self._too_large()(scope, receive, send)
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if replayed:
                return await receive()
            replayed = True
            return {"type": "http.request", "body": body, "more_body": False}

        await self.app(scope, replay, send)
