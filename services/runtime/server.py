"""The one bootstrap every gRPC service uses.

``run_service`` builds a ``grpc.aio`` server with the observability interceptor, 64 MiB limits,
health (overall "" and the full service name, NOT_SERVING until ``load`` has finished),
reflection and a Prometheus port, then serves until SIGTERM/SIGINT and shuts down gracefully.
"""

from __future__ import annotations

import asyncio
import signal
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from typing import Any

import grpc
from grpc_health.v1 import health, health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection
from prometheus_client import start_http_server

from services.runtime.config import (
    GRPC_SERVICE_NAMES,
    MAX_MESSAGE_BYTES,
    ConfigError,
    RuntimeSettings,
    bind_host,
    env_float,
    listen_port,
    metrics_port,
)
from services.runtime.interceptors import ObservabilityInterceptor
from services.runtime.logs import configure_logging, get_logger

GRPC_OPTIONS: list[tuple[str, Any]] = [
    ("grpc.max_receive_message_length", MAX_MESSAGE_BYTES),
    ("grpc.max_send_message_length", MAX_MESSAGE_BYTES),
    # Let long-lived streams (tracking) keep their connection alive through idle periods.
    ("grpc.keepalive_permit_without_calls", 1),
    ("grpc.http2.min_ping_interval_without_data_ms", 10_000),
]


@dataclass
class ServiceDefinition:
    """What one process serves: its servicer, how to register it, and start-up work."""

    name: str  # short name: "mapper"
    servicer: Any
    add_to_server: Callable[[Any, grpc.aio.Server], None]
    # Awaited after the port is bound and before health turns SERVING (load models, tables).
    load: Callable[[], Awaitable[None]] | None = None
    # Awaited on shutdown after the server stopped (close channels, flush stores).
    close: Callable[[], Awaitable[None]] | None = None
    extra_service_names: list[str] = field(default_factory=list)

    @property
    def full_name(self) -> str:
        return GRPC_SERVICE_NAMES[self.name]

# Channel options of a client of several replicas (the gateway's backend channels): spread
# calls over every address the target resolves to (a headless Service's pods); with one
# address it is the same as the default.
ROUND_ROBIN: tuple[str, Any] = ("grpc.lb_policy_name", "round_robin")


def server_options() -> list[tuple[str, Any]]:
    """GRPC_OPTIONS plus ADAVLG_GRPC_MAX_CONNECTION_AGE_S (0 = off): a server that closes
    connections after that age (calls in flight get 30 s to finish) makes round-robin
    clients re-resolve, so they find replicas added after they connected."""
    age_s = env_float("ADAVLG_GRPC_MAX_CONNECTION_AGE_S", 0.0)
    if age_s < 0:
        raise ConfigError(f"ADAVLG_GRPC_MAX_CONNECTION_AGE_S={age_s:g} must be >= 0")
    # gRPC binds with SO_REUSEPORT by default: a second stack would start "fine" on the same
    # ports and the kernel would split calls between old and new processes.
    options = [*GRPC_OPTIONS, ("grpc.so_reuseport", 0)]
    if not age_s:
        return options
    return [*options, ("grpc.max_connection_age_ms", int(age_s * 1000)),
            ("grpc.max_connection_age_grace_ms", 30_000)]


def create_server(defn: ServiceDefinition, port: int, host: str | None = None,
                  ) -> tuple[grpc.aio.Server, health.aio.HealthServicer, int]:
    """Build (not start) the server; returns it, its health servicer and the bound port."""
    server = grpc.aio.server(interceptors=[ObservabilityInterceptor(defn.name)],
                             options=server_options())
    defn.add_to_server(defn.servicer, server)
    health_servicer = health.aio.HealthServicer()
    health_pb2_grpc.add_HealthServicer_to_server(health_servicer, server)
    names = [defn.full_name, *defn.extra_service_names]
    reflection.enable_server_reflection(
        [*names, health_pb2.DESCRIPTOR.services_by_name["Health"].full_name,
         reflection.SERVICE_NAME], server)
    address = f"{host or bind_host()}:{port}"
    try:
        bound = server.add_insecure_port(address)
    except RuntimeError as exc:  # what grpc raises when the port is taken
        bound = 0
        why = str(exc).split(";")[0]
    else:
        why = ""
    if bound == 0:
        raise OSError(f"{defn.name}: cannot bind {address} (in use by another process? "
                      f"{why or 'bind failed'})")
    return server, health_servicer, bound


async def set_health(health_servicer: health.aio.HealthServicer, names: list[str],
                     serving: bool) -> None:
    status = (health_pb2.HealthCheckResponse.SERVING if serving
              else health_pb2.HealthCheckResponse.NOT_SERVING)
    for name in ["", *names]:
        await health_servicer.set(name, status)


async def serve(defn: ServiceDefinition, *, port: int | None = None,
                stop_event: asyncio.Event | None = None) -> None:
    """Run one service until ``stop_event`` is set or SIGTERM/SIGINT arrives."""
    settings = RuntimeSettings.from_env()
    log = get_logger("adavlg.runtime")
    port = listen_port(defn.name) if port is None else port
    server, health_servicer, bound = create_server(defn, port)
    names = [defn.full_name, *defn.extra_service_names]
    await set_health(health_servicer, names, serving=False)
    await server.start()
    if defn.name in ("perception", "reasoner", "mapper", "scorer", "tracker"):
        start_http_server(metrics_port(defn.name), addr=bind_host())
    log.info("listening", port=bound, grpc_service=defn.full_name)

    stop = stop_event or asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, stop.set)
    try:
        if defn.load is not None:
            started = loop.time()
            await defn.load()
            log.info("loaded", seconds=round(loop.time() - started, 3))
        await set_health(health_servicer, names, serving=True)
        log.info("serving", grpc_service=defn.full_name)
        await stop.wait()
        log.info("shutting down", grace_s=settings.grace_s)
    finally:
        await health_servicer.enter_graceful_shutdown()
        await server.stop(grace=settings.grace_s)
        if defn.close is not None:
            await defn.close()
        log.info("stopped")


def run_service(make_definition: Callable[[], ServiceDefinition]) -> None:
    """Entry point of ``python -m services.<name>``."""
    settings = RuntimeSettings.from_env()
    defn = make_definition()
    configure_logging(defn.name, settings.log_level, settings.log_format)
    asyncio.run(serve(defn))
