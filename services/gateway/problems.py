"""RFC 9457 problem+json errors, request ids and HTTP metrics for the gateway."""

from __future__ import annotations

import json
import time
import uuid
from typing import Any

import grpc
import structlog
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from services.runtime.errors import (
    FieldViolation,
    InvalidArgumentError,
    ServiceError,
    violations_from_rpc_error,
)
from services.runtime.interceptors import REQUEST_ID_KEY, request_id_var
from services.runtime.metrics import HTTP_LATENCY

PROBLEM_JSON = "application/problem+json"
_log = structlog.get_logger("adavlg.http")

# gRPC status of a backend -> HTTP status of the gateway (serving.md §2).
GRPC_TO_HTTP: dict[grpc.StatusCode, int] = {
    grpc.StatusCode.INVALID_ARGUMENT: 422, grpc.StatusCode.NOT_FOUND: 404,
    grpc.StatusCode.FAILED_PRECONDITION: 409, grpc.StatusCode.RESOURCE_EXHAUSTED: 429,
    grpc.StatusCode.UNAVAILABLE: 503, grpc.StatusCode.DEADLINE_EXCEEDED: 504,
    grpc.StatusCode.UNIMPLEMENTED: 501, grpc.StatusCode.CANCELLED: 499,
}
_TITLES = {400: "Bad Request", 404: "Not Found", 405: "Method Not Allowed", 409: "Conflict",
           413: "Content Too Large", 415: "Unsupported Media Type", 422: "Unprocessable Content",
           429: "Too Many Requests", 499: "Client Closed Request", 500: "Internal Server Error",
           501: "Not Implemented", 503: "Service Unavailable", 504: "Gateway Timeout"}


class FieldError(BaseModel):
    field: str
    description: str


class Problem(BaseModel):
    """An RFC 9457 problem document with the request id and field errors."""

    type: str = "about:blank"
    title: str
    status: int
    detail: str = ""
    instance: str = ""
    request_id: str = ""
    errors: list[FieldError] = []


PROBLEM_RESPONSES: dict[int | str, dict[str, Any]] = {
    code: {"model": Problem, "content": {PROBLEM_JSON: {}}, "description": _TITLES[code]}
    for code in (404, 413, 422, 501, 503, 504)
}


def problem_response(status: int, detail: str, *, instance: str = "",
                     errors: list[FieldViolation] | None = None,
                     headers: dict[str, str] | None = None, **extra: Any) -> JSONResponse:
    body = Problem(title=_TITLES.get(status, "Error"), status=status, detail=detail,
                   instance=instance, request_id=request_id_var.get(),
                   errors=[FieldError(field=v.field, description=v.description)
                           for v in errors or []]).model_dump()
    body.update(extra)
    return JSONResponse(body, status_code=status, media_type=PROBLEM_JSON, headers=headers)


def _loc_to_field(loc: tuple[Any, ...]) -> str:
    parts = [p for p in loc if p not in ("body", "query", "path")]
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "body"


def install_problem_handlers(app: FastAPI) -> None:
    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        return problem_response(exc.status_code, str(exc.detail), instance=request.url.path,
                                headers=dict(exc.headers or {}))

    @app.exception_handler(RequestValidationError)
    async def validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
        violations = [FieldViolation(_loc_to_field(tuple(e.get("loc", ()))), e.get("msg", ""))
                      for e in exc.errors()]
        return problem_response(422, "request does not match the schema",
                                instance=request.url.path, errors=violations)

    @app.exception_handler(InvalidArgumentError)
    async def invalid_argument(request: Request, exc: InvalidArgumentError) -> JSONResponse:
        return problem_response(422, str(exc), instance=request.url.path, errors=exc.violations)

    @app.exception_handler(ServiceError)
    async def service_error(request: Request, exc: ServiceError) -> JSONResponse:
        return problem_response(GRPC_TO_HTTP.get(exc.code, 500), str(exc),
                                instance=request.url.path)

    @app.exception_handler(grpc.aio.AioRpcError)
    async def backend_error(request: Request, exc: grpc.aio.AioRpcError) -> JSONResponse:
        status = GRPC_TO_HTTP.get(exc.code(), 502)
        return problem_response(status, exc.details() or exc.code().name,
                                instance=request.url.path, errors=violations_from_rpc_error(exc),
                                backend_code=exc.code().name)


class RequestContextMiddleware:
    """Outermost ASGI layer: request id in/out, access log, metrics, problem+json for 413.

    Starlette's body-size limit answers 413 as text/plain before any exception handler runs,
    so this layer rewrites that one response into a problem document.
    """

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1")
                   for k, v in scope.get("headers", [])}
        given = headers.get(REQUEST_ID_KEY, "")
        rid = given if 0 < len(given) <= 128 else uuid.uuid4().hex
        token = request_id_var.set(rid)
        structlog.contextvars.bind_contextvars(request_id=rid)
        start = time.perf_counter()
        state: dict[str, Any] = {"status": 500, "rewrite": False}

        async def send_wrapper(message: Message) -> None:
            if message["type"] == "http.response.start":
                state["status"] = message["status"]
                raw = [(k, v) for k, v in message.get("headers", [])
                       if k.lower() != REQUEST_ID_KEY.encode()]
                ctype = next((v for k, v in raw if k.lower() == b"content-type"), b"")
                if message["status"] == 413 and PROBLEM_JSON.encode() not in ctype:
                    state["rewrite"] = True
                    return
                message["headers"] = [*raw, (REQUEST_ID_KEY.encode(), rid.encode())]
            elif message["type"] == "http.response.body" and state["rewrite"]:
                if message.get("more_body", False):
                    return
                body = json.dumps(Problem(
                    title=_TITLES[413], status=413, instance=scope.get("path", ""),
                    detail="request body exceeds the gateway limit", request_id=rid,
                ).model_dump()).encode()
                await send({"type": "http.response.start", "status": 413, "headers": [
                    (b"content-type", PROBLEM_JSON.encode()),
                    (b"content-length", str(len(body)).encode()),
                    (REQUEST_ID_KEY.encode(), rid.encode())]})
                await send({"type": "http.response.body", "body": body})
                return
            await send(message)

        try:
            await self.app(scope, receive, send_wrapper)
        finally:
            elapsed = time.perf_counter() - start
            route = scope.get("route")
            path_tmpl = getattr(route, "path", "unmatched")
            HTTP_LATENCY.labels(path_tmpl, scope.get("method", ""),
                                str(state["status"])).observe(elapsed)
            if not scope.get("path", "").startswith(("/healthz", "/metrics")):
                _log.info("http", method=scope.get("method"), path=scope.get("path"),
                          status=state["status"], ms=round(elapsed * 1000, 2))
            structlog.contextvars.unbind_contextvars("request_id")
            request_id_var.reset(token)
