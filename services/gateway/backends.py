"""Channels and stubs to the backend services, made once per gateway process."""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field

import grpc
from grpc_health.v1 import health_pb2, health_pb2_grpc

from adavlg.v1 import (
    mapper_pb2_grpc,
    perception_pb2_grpc,
    reasoner_pb2_grpc,
    scorer_pb2_grpc,
    tracker_pb2_grpc,
)
from services.runtime.config import BACKEND_NAMES, GRPC_SERVICE_NAMES, service_addr
from services.runtime.server import GRPC_OPTIONS, ROUND_ROBIN


@dataclass
class Backends:
    """One ``grpc.aio`` channel per backend and the typed stubs on it."""

    addresses: dict[str, str]
    channels: dict[str, grpc.aio.Channel] = field(default_factory=dict)

    @classmethod
    def from_env(cls) -> Backends:
        return cls({name: service_addr(name) for name in BACKEND_NAMES})

    def open(self) -> None:
        for name, addr in self.addresses.items():
            self.channels[name] = grpc.aio.insecure_channel(addr,
                                                            options=[*GRPC_OPTIONS, ROUND_ROBIN])
        self.perception = perception_pb2_grpc.PerceptionServiceStub(self.channels["perception"])
        self.reasoner = reasoner_pb2_grpc.ReasonerServiceStub(self.channels["reasoner"])
        self.mapper = mapper_pb2_grpc.MapperServiceStub(self.channels["mapper"])
        self.scorer = scorer_pb2_grpc.ScorerServiceStub(self.channels["scorer"])
        self.tracker = tracker_pb2_grpc.TrackerServiceStub(self.channels["tracker"])

    async def close(self) -> None:
        await asyncio.gather(*(ch.close() for ch in self.channels.values()))
        self.channels.clear()

    async def health(self, timeout_s: float = 1.0) -> dict[str, str]:
        """Health status name of every backend ("SERVING", "NOT_SERVING", "UNREACHABLE")."""

        async def one(name: str) -> tuple[str, str]:
            stub = health_pb2_grpc.HealthStub(self.channels[name])
            try:
                resp = await stub.Check(
                    health_pb2.HealthCheckRequest(service=GRPC_SERVICE_NAMES[name]),
                    timeout=timeout_s)
            except grpc.aio.AioRpcError as exc:
                return name, ("UNREACHABLE" if exc.code() in (
                    grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.DEADLINE_EXCEEDED)
                    else exc.code().name)
            return name, health_pb2.HealthCheckResponse.ServingStatus.Name(resp.status)

        return dict(await asyncio.gather(*(one(n) for n in self.channels)))
