"""``adavlg.v1.GraspService``: the gateway's gRPC twin of POST /v1/grasps."""

from __future__ import annotations

from collections.abc import AsyncIterator

import grpc

from adavlg.v1 import grasp_pb2 as pb
from adavlg.v1 import grasp_pb2_grpc as pb_grpc
from services.gateway.replay import PlanRecorder
from services.runtime.errors import UnimplementedError


class GraspServicer(pb_grpc.GraspServiceServicer):
    def __init__(self, planner: PlanRecorder) -> None:
        self.planner = planner

    async def PlanGrasp(self, request: pb.PlanGraspRequest,
                        context: grpc.aio.ServicerContext) -> pb.PlanGraspResponse:
        return await self.planner.plan(request)

    async def TrackGrasp(self, request_iterator: AsyncIterator[pb.TrackGraspRequest],
                         context: grpc.aio.ServicerContext) -> AsyncIterator[pb.TrackGraspResponse]:
        raise UnimplementedError(
            "TrackGrasp (dynamic mode) is not available in this release; it lands with the "
            "temporal prior (tracker).")
        yield pb.TrackGraspResponse()  # unreachable; makes this an async generator like the API
