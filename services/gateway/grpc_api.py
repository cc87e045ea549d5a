"""``adavlg.v1.GraspService``: the gateway's gRPC twin of POST /v1/grasps and GET /v1/grasps/{id}.
"""

from __future__ import annotations

from collections.abc import AsyncIterator

import grpc

from adavlg.v1 import grasp_pb2 as pb
from adavlg.v1 import grasp_pb2_grpc as pb_grpc
from services.gateway import tracking
from services.gateway.replay import PlanRecorder
from services.runtime.errors import InvalidArgumentError


class GraspServicer(pb_grpc.GraspServiceServicer):
    def __init__(self, recorder: PlanRecorder) -> None:
        self.recorder = recorder

    async def PlanGrasp(self, request: pb.PlanGraspRequest,
                        context: grpc.aio.ServicerContext) -> pb.PlanGraspResponse:
        return await self.recorder.plan(request)

    async def GetPlan(self, request: pb.GetPlanRequest,
                      context: grpc.aio.ServicerContext) -> pb.GetPlanResponse:
        if not request.request_id:
            raise InvalidArgumentError.single("request_id", "required: the request id the "
                                                            "plan was answered under")
        record = await self.recorder.require(request.request_id)
        answer = pb.GetPlanResponse(plan=pb.PlanGraspResponse.FromString(record.response_pb),
                                    hand=record.hand)
        answer.planned_at.FromNanoseconds(int(record.created_unix_s * 1e9))
        if request.include_request:
            answer.request.ParseFromString(record.request_pb)
        return answer

    async def TrackGrasp(self, request_iterator: AsyncIterator[pb.TrackGraspRequest],
                         context: grpc.aio.ServicerContext) -> AsyncIterator[pb.TrackGraspResponse]:
        """Mode dynamic: the plan first, then one update per processed frame
        (`services.gateway.tracking`); a plan without grasps ends the stream after it."""
        start = tracking.check_start(await anext(aiter(request_iterator), None))
        plan, scene = await self.recorder.plan_with_scene(start)
        yield pb.TrackGraspResponse(request_id=plan.request_id, plan=plan)
        init = tracking.track_init(start, plan, scene)
        if init is None:
            return
        planner = self.recorder.planner
        async for update in tracking.relay(planner.backends, init, request_iterator,
                                           planner.metadata()):
            yield pb.TrackGraspResponse(request_id=plan.request_id, update=update)
