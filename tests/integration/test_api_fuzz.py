"""Property-based fuzzing of the gateway's HTTP API from its own OpenAPI document
(schemathesis): whatever a client sends, the answer is never a 5xx, always has the declared
content type, and matches the schema declared for its status."""

from __future__ import annotations

from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings

from services.gateway.app import create_app
from tests.conftest import Stack

schemathesis = pytest.importorskip("schemathesis")
from schemathesis.checks import (  # noqa: E402 (after the importorskip)
    content_type_conformance,
    not_a_server_error,
    response_schema_conformance,
)

# Examples per operation: enough to reach every field's edge values, small enough for CI
# on two cores (POST /v1/grasps runs the mapper on what validates).
MAX_EXAMPLES = 30
# The operations as the app declares them (no stack needed to list them).
OPERATIONS = [(path, method.upper())
              for path, item in create_app(serve_grpc=False).openapi()["paths"].items()
              for method in item]


@pytest.fixture(scope="module")
def api(stack: Stack) -> Any:
    return schemathesis.openapi.from_url(f"{stack.http_url}/openapi.json")


@pytest.mark.parametrize(("path", "method"), OPERATIONS)
def test_no_input_breaks_the_gateway(api: Any, path: str, method: str) -> None:
    operation = api[path][method]

    @given(case=operation.as_strategy())
    @settings(max_examples=MAX_EXAMPLES, deadline=None, derandomize=True,
              suppress_health_check=list(HealthCheck), database=None)
    def call(case: Any) -> None:
        case.call_and_validate(
            checks=[not_a_server_error, content_type_conformance, response_schema_conformance],
            timeout=60)

    call()
