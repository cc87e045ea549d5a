"""Domain errors and their gRPC rich-status form (google.rpc.Status + BadRequest)."""

from __future__ import annotations

from dataclasses import dataclass

import grpc
from google.protobuf import any_pb2
from google.rpc import code_pb2, error_details_pb2, status_pb2
from grpc_status import rpc_status

from adavlg.codecs import FieldViolation, InvalidArgumentError
from adavlg.rich_status import field_violations as violations_from_rpc_error

__all__ = [
    "FailedPreconditionError",
    "FieldViolation",
    "InvalidArgumentError",
    "NotFoundError",
    "ServiceError",
    "UnimplementedError",
    "to_rpc_status",
    "violations_from_rpc_error",
]


class ServiceError(Exception):
    """An error with a gRPC status code that a servicer raises instead of aborting itself."""

    code: grpc.StatusCode = grpc.StatusCode.INTERNAL


class NotFoundError(ServiceError):
    code = grpc.StatusCode.NOT_FOUND


class UnimplementedError(ServiceError):
    """A capability that lands in a later release; the message says which."""

    code = grpc.StatusCode.UNIMPLEMENTED


class FailedPreconditionError(ServiceError):
    code = grpc.StatusCode.FAILED_PRECONDITION


class ResourceExhaustedError(ServiceError):
    code = grpc.StatusCode.RESOURCE_EXHAUSTED


@dataclass(frozen=True)
class RichStatus(grpc.Status):
    """A ``grpc.Status`` whose trailing metadata carries the google.rpc.Status and extras."""

    code: grpc.StatusCode
    details: str
    trailing_metadata: tuple[tuple[str, str | bytes], ...]


def to_rpc_status(exc: BaseException,
                  extra_metadata: tuple[tuple[str, str], ...] = ()) -> grpc.Status:
    """Map a domain exception to a rich ``grpc.Status`` (BadRequest details for bad fields).

    A backend's error (the gateway calling a service) passes through with its code, message
    and details, so the client sees the field violations the backend found.
    """
    if isinstance(exc, grpc.aio.AioRpcError):
        details = tuple((k, v) for k, v in (exc.trailing_metadata() or ())
                        if k == "grpc-status-details-bin")
        return RichStatus(exc.code(), exc.details() or exc.code().name,
                          (*details, *extra_metadata))
    if isinstance(exc, InvalidArgumentError):
        detail = any_pb2.Any()
        detail.Pack(error_details_pb2.BadRequest(field_violations=[
            error_details_pb2.BadRequest.FieldViolation(field=v.field, description=v.description)
            for v in exc.violations]))
        status = status_pb2.Status(code=code_pb2.INVALID_ARGUMENT, message=str(exc),
                                   details=[detail])
    else:
        code = exc.code if isinstance(exc, ServiceError) else grpc.StatusCode.INTERNAL
        message = (str(exc) if isinstance(exc, ServiceError)
                   else f"internal error: {type(exc).__name__}")
        status = status_pb2.Status(code=code.value[0], message=message)
    base = rpc_status.to_status(status)
    return RichStatus(base.code, base.details, (*base.trailing_metadata, *extra_metadata))
