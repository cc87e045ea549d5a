"""Gateway HTTP behaviour without backends: problem+json, request ids, limits, readiness."""

from __future__ import annotations

import base64
import io
import json
from collections.abc import Iterator

import numpy as np
import pytest
from fastapi.testclient import TestClient

from adavlg.codecs import InvalidArgumentError
from services.gateway.app import create_app
from services.gateway.backends import Backends
from services.gateway.schemas import PlanGraspIn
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


_VIEW = {"intrinsics": {"fx": 100.0, "fy": 100.0, "cx": 2.0, "cy": 2.0, "width": 4,
                        "height": 4},
         "camera_to_world": {"position_m": [0, 0, 0.6], "orientation_xyzw": [1, 0, 0, 0]}}


def _npy(arr: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr)
    return buf.getvalue()


def test_a_pixel_target_reaches_the_backends_rather_than_failing_in_the_gateway(
        client: TestClient) -> None:
    body = {"hand": "dh3", "mode": "cluttered", "views": [{**_VIEW, "depth": {
        "dtype": "float32", "shape": [4, 4], "data_b64": base64.b64encode(
            np.full((4, 4), 0.5, np.float32).tobytes()).decode()}}],
        "target": {"pixel": {"view_index": 0, "u": 1, "v": 2}}}
    req = PlanGraspIn.model_validate(body).to_proto()
    assert (req.target.pixel.view_index, req.target.pixel.u, req.target.pixel.v) == (0, 1, 2)
    assert client.post("/v1/grasps", json=body).status_code == 503  # backends down, not 500


@pytest.mark.parametrize("path, value", [
    (("target", "instance_id"), 2 ** 31), (("constraints", "max_candidates"), 2 ** 32),
    (("views", 0, "intrinsics", "width"), 2 ** 32), (("target", "pixel", "u"), -1)])
def test_integers_beyond_their_proto_width_are_422_naming_the_field(
        client: TestClient, path: tuple, value: int) -> None:
    body: dict = {"hand": "dh3", "mode": "cluttered", "views": [json.loads(json.dumps(_VIEW))],
                  "target": {"pixel": {"view_index": 0, "u": 1, "v": 1}},
                  "constraints": {}}
    if path[0] == "target" and path[1] == "instance_id":
        body["target"] = {}
    node = body
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    resp = client.post("/v1/grasps", json=body)
    assert resp.status_code == 422
    assert ".".join(str(k) for k in path).replace(".0.", "[0].") in \
        [e["field"] for e in resp.json()["errors"]]


def test_ragged_or_float32_overflowing_lists_are_422_naming_the_field(
        client: TestClient) -> None:
    for points, problem in (([[0, 0, 0], [0, 0]], "ragged"), ([[1e300, 0, 0]], "float32")):
        resp = client.post("/v1/grasps", json={"hand": "allegro", "interface": {
            "object": {"points_m": points}, "cgrs": []}})
        assert resp.status_code == 422, resp.text
        error = resp.json()["errors"][0]
        assert error["field"] == "interface.object.points_m" and problem in error["description"]


@pytest.mark.parametrize("files, field", [
    ({"arrays": ("a.npy", _npy(np.zeros((4, 4), np.float32)))}, "arrays"),
    ({"depth_0": ("d.npy", _npy(np.full((4, 4), 66136, np.int32)))}, "depth_0"),
    ({"mask_0": ("m.npy", _npy(np.full((4, 4), -1, np.int32)))}, "mask_0"),
    ({"mask_0": ("m.npy", _npy(np.full((4, 4), 0.5, np.float32)))}, "mask_0"),
])
def test_multipart_files_that_would_be_misread_are_422_naming_the_part(
        client: TestClient, files: dict, field: str) -> None:
    request = {"hand": "dh3", "mode": "cluttered", "views": [_VIEW]}
    resp = client.post("/v1/grasps", data={"request": json.dumps(request)}, files=files)
    assert resp.status_code == 422, resp.text
    assert resp.json()["errors"][0]["field"] == field


def test_a_request_part_that_is_not_utf8_is_422(client: TestClient) -> None:
    resp = client.post("/v1/grasps", files={"request": ("r.json", b"\xff\xfe{}")})
    assert resp.status_code == 422 and resp.json()["errors"][0]["field"] == "request"


def test_an_image_that_claims_a_huge_size_is_refused_not_decoded() -> None:
    from PIL import Image

    from services.gateway.uploads import _load_array

    buf = io.BytesIO()
    Image.new("1", (15000, 15000)).save(buf, format="PNG")  # a few kB for 2.25e8 pixels
    with pytest.raises(InvalidArgumentError, match="too large") as err:
        _load_array(buf.getvalue(), "depth_0")
    assert err.value.violations[0].field == "depth_0"


class _Client:
    """A connection that hangs up on its ``hang_up_at``-th check."""

    def __init__(self, hang_up_at: int | None) -> None:
        self.checks, self.hang_up_at = 0, hang_up_at

    async def is_disconnected(self) -> bool:
        self.checks += 1
        return self.hang_up_at is not None and self.checks >= self.hang_up_at


def test_a_plan_is_cancelled_when_its_http_client_hangs_up() -> None:
    import asyncio

    from services.gateway.app import ClientGoneError, unless_disconnected

    state = {"cancelled": False}

    async def plan() -> str:
        try:
            await asyncio.sleep(10)
        except asyncio.CancelledError:
            state["cancelled"] = True
            raise
        return "done"

    async def run(client: _Client, work: object) -> object:
        return await unless_disconnected(client, work, poll_s=0.01)  # type: ignore[arg-type]

    with pytest.raises(ClientGoneError):
        asyncio.run(run(_Client(3), plan()))
    assert state["cancelled"]

    async def quick() -> str:
        await asyncio.sleep(0.03)
        return "done"

    client = _Client(None)
    assert asyncio.run(run(client, quick())) == "done" and client.checks >= 1
