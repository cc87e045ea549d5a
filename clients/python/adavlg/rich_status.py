"""Read ``google.rpc.BadRequest`` field violations out of a rich gRPC error (sync or aio)."""

from __future__ import annotations

import grpc
from google.rpc import error_details_pb2, status_pb2

from adavlg.codecs import FieldViolation

DETAILS_KEY = "grpc-status-details-bin"


def field_violations(err: grpc.RpcError) -> list[FieldViolation]:
    trailing = err.trailing_metadata() if hasattr(err, "trailing_metadata") else None
    raw = next((v for k, v in (trailing or ()) if k == DETAILS_KEY), None)
    if raw is None:
        return []
    out: list[FieldViolation] = []
    for detail in status_pb2.Status.FromString(raw).details:
        if detail.Is(error_details_pb2.BadRequest.DESCRIPTOR):
            br = error_details_pb2.BadRequest()
            detail.Unpack(br)
            out.extend(FieldViolation(v.field, v.description) for v in br.field_violations)
    return out
