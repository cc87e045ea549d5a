"""ScorerService servicer. The learned decision model lands with the issue titled 5."""

from __future__ import annotations

import grpc

from adavlg.v1 import scorer_pb2 as pb
from adavlg.v1 import scorer_pb2_grpc as pb_grpc
from services.runtime.errors import UnimplementedError
from services.runtime.server import ServiceDefinition


class ScorerServicer(pb_grpc.ScorerServiceServicer):
    async def Score(self, request: pb.ScoreRequest,
                    context: grpc.aio.ServicerContext) -> pb.ScoreResponse:
        raise UnimplementedError(
            "Score is not available in this release: no trained decision model ships yet; it "
            "lands with the grasp scorer (issue 5). Candidates are ranked by CGR probability.")


def definition() -> ServiceDefinition:
    return ServiceDefinition("scorer", ScorerServicer(),
                             pb_grpc.add_ScorerServiceServicer_to_server)
