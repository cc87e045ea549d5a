"""Prometheus metrics shared by every gRPC service and the gateway."""

from __future__ import annotations

from prometheus_client import Counter, Gauge, Histogram

RPC_LATENCY = Histogram(
    "adavlg_rpc_latency_seconds", "Server-side RPC latency.", ["service", "method"],
    buckets=(0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30),
)
RPC_ERRORS = Counter("adavlg_rpc_errors_total", "RPCs that ended with a non-OK code.",
                     ["service", "method", "code"])
RPC_IN_FLIGHT = Gauge("adavlg_rpc_in_flight", "RPCs being handled.", ["service", "method"])
HTTP_LATENCY = Histogram(
    "adavlg_http_latency_seconds", "Gateway HTTP latency.", ["route", "method", "status"],
    buckets=(0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30),
)
PLANS_KEPT = Counter("adavlg_plans_kept_total",
                     "Plans the gateway wrote to its history, by result (ok, failed).",
                     ["result"])
PLAN_WRITE_LATENCY = Histogram(
    "adavlg_plan_write_seconds", "Writing one plan to the history (after the answer).",
    buckets=(0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1),
)
