"""PerceptionService servicer. The spatial prior lands with the issue titled 4."""

from __future__ import annotations

import grpc

from adavlg.v1 import perception_pb2 as pb
from adavlg.v1 import perception_pb2_grpc as pb_grpc
from services.runtime.errors import UnimplementedError
from services.runtime.server import ServiceDefinition


class PerceptionServicer(pb_grpc.PerceptionServiceServicer):
    async def Perceive(self, request: pb.PerceiveRequest,
                       context: grpc.aio.ServicerContext) -> pb.PerceiveResponse:
        raise UnimplementedError(
            "Perceive (multi-view fusion, features, instances, scene CGRs) is not available in "
            "this release; it lands with the spatial prior (issue 4). Use mode 'interface'.")

    async def Ground(self, request: pb.GroundRequest,
                     context: grpc.aio.ServicerContext) -> pb.GroundResponse:
        raise UnimplementedError(
            "Ground (object/part grounding) is not available in this release; it lands with the "
            "cognitive prior.")


def definition() -> ServiceDefinition:
    return ServiceDefinition("perception", PerceptionServicer(),
                             pb_grpc.add_PerceptionServiceServicer_to_server)
