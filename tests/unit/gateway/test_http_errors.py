"""Gateway HTTP behaviour without backends: problem+json, request ids, limits, readiness."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from services.gateway.app import create_app
from services.gateway.backends import Backends
from tests.helpers import free_ports


@pytest.fixture
def client(monkeypatch: pytest.MonkeyPatch) -> Iterator[TestClient]:
    monkeypatch.setenv("ADAVLG_GATEWAY_MAX_BODY_BYTES", "2048")
    # Backends on ports nobody listens on: every one is down.
    ports = free_ports(5)
    backends = Backends({n: f"127.0.0.1:{p}" for n, p in zip(
        ("perception", "reasoner", "mapper", "scorer", "tracker"), ports, strict=True)})
    with TestClient(create_app(backends=backends, serve_grpc=False)) as c:
        yield c


def test_readyz_names_every_backend_that_is_down(client: TestClient) -> None:
    resp = client.get("/readyz")
    assert resp.status_code == 503
    assert resp.headers["content-type"].startswith("application/problem+json")
    body = resp.json()
    assert sorted(body["down"]) == ["mapper", "perception", "reasoner", "scorer", "tracker"]
    assert body["request_id"] and body["status"] == 503
    assert client.get("/healthz").json() == {"status": "ok"}


def test_oversized_body_is_413_problem_json_with_request_id(client: TestClient) -> None:
    resp = client.post("/v1/grasps", content=b"x" * 5000,
                       headers={"content-type": "application/json", "x-request-id": "big-1"})
    assert resp.status_code == 413
    assert resp.headers["content-type"] == "application/problem+json"
    assert resp.json()["request_id"] == "big-1"
    assert resp.headers["x-request-id"] == "big-1"


def test_schema_violation_is_422_with_field_path(client: TestClient) -> None:
    resp = client.post("/v1/grasps", json={"hand": "allegro", "interface": {
        "object": {"points_m": [[0, 0, 0]]},
        "cgrs": [{"contact_point_m": [0, 0], "approach": [0, 0, 1], "baseline": [1, 0, 0],
                  "width_m": 0.05}]}})
    assert resp.status_code == 422
    fields = [e["field"] for e in resp.json()["errors"]]
    assert "interface.cgrs[0].contact_point_m" in fields


def test_unknown_route_and_method_are_problems(client: TestClient) -> None:
    resp = client.get("/v1/nope")
    assert resp.status_code == 404 and resp.json()["title"] == "Not Found"
    resp = client.delete("/healthz")
    assert resp.status_code == 405 and "allow" in resp.headers


def test_backend_down_maps_to_503(client: TestClient) -> None:
    resp = client.get("/v1/hands")
    assert resp.status_code == 503
    assert resp.json()["backend_code"] == "UNAVAILABLE"


def test_request_id_generated_when_absent(client: TestClient) -> None:
    rid = client.get("/healthz").headers["x-request-id"]
    assert len(rid) == 32


def test_openapi_documents_problem_responses(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    assert spec["openapi"].startswith("3.1")
    assert "application/problem+json" in spec["paths"]["/v1/grasps"]["post"]["responses"]["422"][
        "content"]
