"""ReasonerService servicer. The cognitive prior lands in a later issue."""

from __future__ import annotations

import grpc

from adavlg.v1 import reasoner_pb2 as pb
from adavlg.v1 import reasoner_pb2_grpc as pb_grpc
from services.runtime.errors import UnimplementedError
from services.runtime.server import ServiceDefinition

_LATER = "it lands with the cognitive prior (reasoner + RAG store)."


class ReasonerServicer(pb_grpc.ReasonerServiceServicer):
    async def Infer(self, request: pb.InferRequest,
                    context: grpc.aio.ServicerContext) -> pb.InferResponse:
        raise UnimplementedError(f"Infer is not available in this release; {_LATER}")

    async def SearchKnowledge(self, request: pb.SearchKnowledgeRequest,
                              context: grpc.aio.ServicerContext) -> pb.SearchKnowledgeResponse:
        raise UnimplementedError(f"SearchKnowledge is not available in this release; {_LATER}")

    async def AddKnowledge(self, request: pb.AddKnowledgeRequest,
                           context: grpc.aio.ServicerContext) -> pb.AddKnowledgeResponse:
        raise UnimplementedError(f"AddKnowledge is not available in this release; {_LATER}")


def definition() -> ServiceDefinition:
    return ServiceDefinition("reasoner", ReasonerServicer(),
                             pb_grpc.add_ReasonerServiceServicer_to_server)
