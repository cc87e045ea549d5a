"""The gateway keeps its plans: GET /v1/grasps/{id}, its request, its viewer, over HTTP and the
SDK, for plans made over HTTP and over gRPC."""

from __future__ import annotations

import re
import uuid
from pathlib import Path

import httpx
import numpy as np
import pytest

from adavlg.client import AdavlgError, GraspClient
from adavlg.v1 import grasp_pb2
from services.gateway.schemas import PlanGraspIn
from tests.conftest import Stack
from tests.integration.test_interface_mode import _body


def test_an_http_plan_is_kept_and_served_back_exactly(stack: Stack) -> None:
    rid = f"kept-{uuid.uuid4().hex[:8]}"
    posted = httpx.post(f"{stack.http_url}/v1/grasps", json=_body("dh3"), timeout=60,
                        headers={"x-request-id": rid})
    assert posted.status_code == 200 and posted.json()["grasps"]
    kept = httpx.get(f"{stack.http_url}/v1/grasps/{rid}", timeout=10)
    assert kept.status_code == 200 and kept.headers["x-adavlg-hand"] == "dh3"
    assert kept.json() == posted.json()
    binary = httpx.get(f"{stack.http_url}/v1/grasps/{rid}", timeout=10,
                       headers={"accept": "application/x-protobuf"})
    plan = grasp_pb2.PlanGraspResponse.FromString(binary.content)
    assert plan.request_id == rid and len(plan.grasps) == len(posted.json()["grasps"])
    request = grasp_pb2.PlanGraspRequest.FromString(
        httpx.get(f"{stack.http_url}/v1/grasps/{rid}/request", timeout=10).content)
    points = np.frombuffer(request.interface.object.points_m.data, np.float32).reshape(-1, 3)
    np.testing.assert_allclose(points, np.array(_body("dh3")["interface"]["object"]["points_m"]),
                               atol=1e-6)
    listed = httpx.get(f"{stack.http_url}/v1/grasps?limit=50", timeout=10).json()
    mine = next(p for p in listed if p["request_id"] == rid)
    assert mine["hand"] == "dh3" and mine["mode"] == "interface"
    assert mine["links"]["viewer"] == f"/v1/grasps/{rid}/viewer"


def test_the_viewer_draws_the_kept_plan_offline(stack: Stack) -> None:
    rid = f"view-{uuid.uuid4().hex[:8]}"
    posted = httpx.post(f"{stack.http_url}/v1/grasps", json=_body("allegro"), timeout=60,
                        headers={"x-request-id": rid}).json()
    page = httpx.get(f"{stack.http_url}/v1/grasps/{rid}/viewer?top=3", timeout=60)
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    html = page.text
    assert "<canvas" in html and not re.search(r"https?://", html)
    assert rid in html and posted["grasps"][0]["grasp_type"] in html
    assert "hand not drawn" not in html


def test_unknown_plans_and_bad_queries_are_problems(stack: Stack) -> None:
    resp = httpx.get(f"{stack.http_url}/v1/grasps/never-planned", timeout=10)
    assert resp.status_code == 404
    assert resp.headers["content-type"] == "application/problem+json"
    assert "never-planned" in resp.json()["detail"]
    for path in ("/v1/grasps/never-planned/viewer", "/v1/grasps/never-planned/request"):
        assert httpx.get(f"{stack.http_url}{path}", timeout=10).status_code == 404
    resp = httpx.get(f"{stack.http_url}/v1/grasps?limit=0", timeout=10)
    assert resp.status_code == 422 and "limit" in resp.text


def test_a_grpc_plan_is_kept_and_replays_through_the_sdk(stack: Stack, tmp_path: Path) -> None:
    with GraspClient(stack.http_url, stack.grpc_target("gateway"), timeout_s=60) as client:
        request = PlanGraspIn.model_validate(_body("parallel")).to_proto()
        first = client.plan_request(request, request_id="grpc-kept-1")
        kept = client.get_plan("grpc-kept-1")
        assert kept.hand == "parallel" and kept.request_id == "grpc-kept-1"
        np.testing.assert_allclose(kept.T_world_base, first.T_world_base)
        np.testing.assert_allclose(kept.scores, first.scores)
        again = client.plan_request(client.get_plan_request("grpc-kept-1"))
        assert again.grasp_types == first.grasp_types
        page = client.save_viewer("grpc-kept-1", tmp_path / "plan.html", top=2)
        assert "<canvas" in page.read_text()
        with pytest.raises(AdavlgError, match="never-planned"):
            client.get_plan("never-planned")

