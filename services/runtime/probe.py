"""gRPC health probe for compose/k8s: ``python -m services.runtime.probe HOST:PORT [SERVICE]``.

Exit 0 when the server reports SERVING for SERVICE (default: the overall server, ""), 1 when it
reports anything else, 2 when it cannot be reached in time.
"""

from __future__ import annotations

import argparse
import sys

import grpc
from grpc_health.v1 import health_pb2, health_pb2_grpc


def check(target: str, service: str = "", timeout_s: float = 2.0) -> str:
    """Return the status name (``SERVING``, ``NOT_SERVING``, ...) or raise grpc.RpcError."""
    with grpc.insecure_channel(target) as channel:
        stub = health_pb2_grpc.HealthStub(channel)
        resp = stub.Check(health_pb2.HealthCheckRequest(service=service), timeout=timeout_s)
    return health_pb2.HealthCheckResponse.ServingStatus.Name(resp.status)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.runtime.probe")
    parser.add_argument("target", help="HOST:PORT of a gRPC server")
    parser.add_argument("service", nargs="?", default="", help="service name ('' = overall)")
    parser.add_argument("--timeout", type=float, default=2.0, help="seconds")
    args = parser.parse_args(argv)
    try:
        status = check(args.target, args.service, args.timeout)
    except grpc.RpcError as exc:
        print(f"{args.target}: unreachable ({exc.code().name})", file=sys.stderr)
        return 2
    print(f"{args.target} {args.service or '<server>'}: {status}")
    return 0 if status == "SERVING" else 1


if __name__ == "__main__":
    raise SystemExit(main())
