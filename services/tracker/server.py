"""TrackerService servicer. The temporal prior lands in a later issue."""

from __future__ import annotations

from collections.abc import AsyncIterator

import grpc

from adavlg.v1 import tracker_pb2 as pb
from adavlg.v1 import tracker_pb2_grpc as pb_grpc
from services.runtime.errors import UnimplementedError
from services.runtime.server import ServiceDefinition


class TrackerServicer(pb_grpc.TrackerServiceServicer):
    async def Track(self, request_iterator: AsyncIterator[pb.TrackRequest],
                    context: grpc.aio.ServicerContext) -> AsyncIterator[pb.TrackResponse]:
        raise UnimplementedError(
            "Track is not available in this release; it lands with the temporal prior "
            "(feature-field tracking).")
        yield pb.TrackResponse()  # unreachable; makes this an async generator like the API


def definition() -> ServiceDefinition:
    return ServiceDefinition("tracker", TrackerServicer(),
                             pb_grpc.add_TrackerServiceServicer_to_server)
