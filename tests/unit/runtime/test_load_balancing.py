"""The gateway spreads its backend calls over every replica a target resolves to; servers can
bound their connections' age so clients re-resolve, and never share a port with another."""

from __future__ import annotations

import asyncio
import socket

import grpc
import pytest
from grpc_health.v1 import health_pb2, health_pb2_grpc

from adavlg.v1 import mapper_pb2_grpc as pb_grpc
from services.gateway.backends import Backends
from services.launcher import ports_in_use
from services.runtime.config import BACKEND_NAMES, ConfigError
from services.runtime.server import ServiceDefinition, create_server, server_options


class _CountingHealth(health_pb2_grpc.HealthServicer):
    def __init__(self) -> None:
        self.calls = 0

    async def Check(self, request: health_pb2.HealthCheckRequest,
                    context: grpc.aio.ServicerContext) -> health_pb2.HealthCheckResponse:
        self.calls += 1
        return health_pb2.HealthCheckResponse(status=health_pb2.HealthCheckResponse.SERVING)


def test_backend_calls_are_spread_over_every_replica() -> None:
    async def go() -> list[int]:
        servers, counters, ports = [], [], []
        for _ in range(2):
            server = grpc.aio.server()
            counter = _CountingHealth()
            health_pb2_grpc.add_HealthServicer_to_server(counter, server)
            ports.append(server.add_insecure_port("127.0.0.1:0"))
            await server.start()
            servers.append(server)
            counters.append(counter)
        # What a headless Service's DNS name resolves to: one address per pod.
        target = f"ipv4:127.0.0.1:{ports[0]},127.0.0.1:{ports[1]}"
        backends = Backends({name: target for name in BACKEND_NAMES})
        backends.open()
        try:
            for _ in range(10):
                statuses = await backends.health(timeout_s=5.0)
                assert set(statuses.values()) == {"SERVING"}
        finally:
            await backends.close()
            for server in servers:
                await server.stop(None)
        return [c.calls for c in counters]

    calls = asyncio.run(go())
    assert sum(calls) == 10 * len(BACKEND_NAMES)
    assert min(calls) >= 0.3 * sum(calls), calls  # pick_first would send all to one


def test_connection_age_is_off_by_default_and_set_from_the_environment(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("ADAVLG_GRPC_MAX_CONNECTION_AGE_S", raising=False)
    assert "grpc.max_connection_age_ms" not in dict(server_options())
    monkeypatch.setenv("ADAVLG_GRPC_MAX_CONNECTION_AGE_S", "300")
    assert dict(server_options())["grpc.max_connection_age_ms"] == 300_000
    monkeypatch.setenv("ADAVLG_GRPC_MAX_CONNECTION_AGE_S", "-1")
    with pytest.raises(ConfigError, match="ADAVLG_GRPC_MAX_CONNECTION_AGE_S"):
        server_options()


def test_a_second_server_on_a_taken_port_fails_instead_of_sharing_it() -> None:
    # gRPC's default SO_REUSEPORT let a second stack bind the same ports silently, the kernel
    # then splitting calls between the old processes and the new ones.
    async def go() -> None:
        first, _, port = create_server(ServiceDefinition(
            "mapper", pb_grpc.MapperServiceServicer(), pb_grpc.add_MapperServiceServicer_to_server),
            0, host="127.0.0.1")
        await first.start()
        try:
            with pytest.raises(OSError, match=f"mapper: cannot bind 127.0.0.1:{port}"):
                create_server(ServiceDefinition(
                    "mapper", pb_grpc.MapperServiceServicer(),
                    pb_grpc.add_MapperServiceServicer_to_server), port, host="127.0.0.1")
        finally:
            await first.stop(None)

    asyncio.run(go())


@pytest.mark.parametrize("host", ["127.0.0.1", "0.0.0.0", "::", "::1", "localhost"])
def test_the_launcher_finds_a_taken_port_on_any_bind_host(
        host: str, monkeypatch: pytest.MonkeyPatch) -> None:
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen()
        port = listener.getsockname()[1]
        monkeypatch.setenv("ADAVLG_MAPPER_PORT", str(port))
        monkeypatch.setenv("ADAVLG_MAPPER_METRICS_PORT", str(port))
        taken = ports_in_use(["mapper"], host)  # never a traceback, IPv6 hosts too
    both = [f"mapper gRPC {port}", f"mapper metrics {port}"]
    # The listener is IPv4: an IPv6 bind host may or may not reach it.
    assert taken == both or (host in ("::", "::1") and taken == [])
