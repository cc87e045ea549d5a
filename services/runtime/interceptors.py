"""One aio server interceptor: request id, structured logs, Prometheus metrics, rich errors.

Servicers raise domain errors (``InvalidArgumentError``, ``NotFoundError`` ...); this layer turns
them into ``google.rpc.Status`` so no servicer repeats error plumbing.
"""

from __future__ import annotations

import asyncio
import contextvars
import time
import uuid
from collections.abc import AsyncIterator, Awaitable, Callable
from typing import Any

import grpc
import structlog

from services.runtime.errors import InvalidArgumentError, ServiceError, to_rpc_status
from services.runtime.metrics import RPC_ERRORS, RPC_IN_FLIGHT, RPC_LATENCY

REQUEST_ID_KEY = "x-request-id"
request_id_var: contextvars.ContextVar[str] = contextvars.ContextVar("request_id", default="")
_log = structlog.get_logger("adavlg.rpc")


def current_request_id() -> str:
    return request_id_var.get()


def _request_id(metadata: tuple[tuple[str, Any], ...] | None) -> str:
    for key, value in metadata or ():
        if key == REQUEST_ID_KEY and isinstance(value, str) and 0 < len(value) <= 128:
            return value
    return uuid.uuid4().hex


def _code_of(exc: BaseException) -> grpc.StatusCode:
    if isinstance(exc, grpc.aio.AioRpcError):
        return exc.code()
    if isinstance(exc, InvalidArgumentError):
        return grpc.StatusCode.INVALID_ARGUMENT
    if isinstance(exc, ServiceError):
        return exc.code
    return grpc.StatusCode.INTERNAL


class ObservabilityInterceptor(grpc.aio.ServerInterceptor):
    """Wraps every handler (unary and streaming) of one service process."""

    def __init__(self, service: str) -> None:
        self._service = service

    async def intercept_service(
        self,
        continuation: Callable[[grpc.HandlerCallDetails], Awaitable[grpc.RpcMethodHandler]],
        details: grpc.HandlerCallDetails,
    ) -> grpc.RpcMethodHandler:
        handler = await continuation(details)
        if handler is None:
            return handler
        method = details.method
        # Health and reflection are polled constantly: keep them out of logs and metrics.
        if method.startswith(("/grpc.health.", "/grpc.reflection.")):
            return handler
        rid = _request_id(details.invocation_metadata)
        service = self._service

        def begin(context: grpc.aio.ServicerContext) -> float:
            request_id_var.set(rid)
            structlog.contextvars.bind_contextvars(request_id=rid, method=method)
            RPC_IN_FLIGHT.labels(service, method).inc()
            context.set_trailing_metadata(((REQUEST_ID_KEY, rid),))
            return time.perf_counter()

        async def finish(context: grpc.aio.ServicerContext, start: float,
                         exc: BaseException | None) -> None:
            elapsed = time.perf_counter() - start
            RPC_IN_FLIGHT.labels(service, method).dec()
            RPC_LATENCY.labels(service, method).observe(elapsed)
            if exc is None:
                code = context.code() or grpc.StatusCode.OK
            elif isinstance(exc, asyncio.CancelledError):
                code = grpc.StatusCode.CANCELLED
            elif isinstance(exc, grpc.aio.AbortError):
                code = context.code() or grpc.StatusCode.UNKNOWN
            else:
                code = _code_of(exc)
            if code != grpc.StatusCode.OK:
                RPC_ERRORS.labels(service, method, code.name).inc()
            log = _log.info if code == grpc.StatusCode.OK else _log.warning
            detail = None if exc is None or isinstance(exc, grpc.aio.AbortError) else str(exc)
            log("rpc", code=code.name, ms=round(elapsed * 1000, 2), error=detail)
            if exc is not None and not isinstance(exc, (grpc.aio.AbortError,
                                                        asyncio.CancelledError)):
                if not isinstance(exc, (InvalidArgumentError, ServiceError,
                                        grpc.aio.AioRpcError)):
                    _log.exception("unhandled error in handler", exc_info=exc)
                await context.abort_with_status(to_rpc_status(exc, ((REQUEST_ID_KEY, rid),)))

        if handler.unary_unary:
            inner_uu = handler.unary_unary

            async def unary_unary(request: Any, context: grpc.aio.ServicerContext) -> Any:
                start = begin(context)
                try:
                    response = await inner_uu(request, context)
                except BaseException as exc:
                    await finish(context, start, exc)
                    raise
                await finish(context, start, None)
                return response

            return grpc.unary_unary_rpc_method_handler(
                unary_unary, handler.request_deserializer, handler.response_serializer)

        def wrap_stream(inner: Callable[..., AsyncIterator[Any]]) -> Callable[..., Any]:
            async def streaming(request: Any, context: grpc.aio.ServicerContext) -> Any:
                start = begin(context)
                try:
                    async for item in inner(request, context):
                        yield item
                except BaseException as exc:
                    await finish(context, start, exc)
                    raise
                await finish(context, start, None)
            return streaming

        if handler.unary_stream:
            return grpc.unary_stream_rpc_method_handler(
                wrap_stream(handler.unary_stream), handler.request_deserializer,
                handler.response_serializer)
        if handler.stream_stream:
            return grpc.stream_stream_rpc_method_handler(
                wrap_stream(handler.stream_stream), handler.request_deserializer,
                handler.response_serializer)
        if handler.stream_unary:
            inner_su = handler.stream_unary

            async def stream_unary(request_iter: Any, context: grpc.aio.ServicerContext) -> Any:
                start = begin(context)
                try:
                    response = await inner_su(request_iter, context)
                except BaseException as exc:
                    await finish(context, start, exc)
                    raise
                await finish(context, start, None)
                return response

            return grpc.stream_unary_rpc_method_handler(
                stream_unary, handler.request_deserializer, handler.response_serializer)
        return handler
