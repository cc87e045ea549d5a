"""The gateway keeps its plans: GET /v1/grasps/{id}, its request, its viewer, over HTTP and the
SDK, for plans made over HTTP and over gRPC."""

from __future__ import annotations

import re
import subprocess
import sys
import uuid
from pathlib import Path

import grpc
import httpx
import numpy as np
import pytest

from adavlg.client import AdavlgError, GraspClient
from adavlg.codecs import plan_path
from adavlg.rich_status import field_violations
from adavlg.v1 import grasp_pb2, grasp_pb2_grpc
from services.gateway.schemas import PlanGraspIn
from tests.conftest import Stack
from tests.helpers import ROOT
from tests.integration.test_interface_mode import _body


def test_an_http_plan_is_kept_and_served_back_exactly(stack: Stack) -> None:
    rid = f"kept-{uuid.uuid4().hex[:8]}"
    posted = httpx.post(f"{stack.http_url}/v1/grasps", json=_body("dh3"), timeout=60,
                        headers={"x-request-id": rid})
    assert posted.status_code == 200 and posted.json()["grasps"]
    assert posted.headers["content-location"] == f"/v1/grasps/{rid}"
    assert posted.headers["link"].startswith(f"</v1/grasps/{rid}/viewer>")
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
    assert posted["scorer_model_version"] and posted["scorer_model_version"] in html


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


def test_grpc_get_plan_answers_not_found_and_field_violations(stack: Stack) -> None:
    with grpc.insecure_channel(stack.grpc_target("gateway")) as channel:
        stub = grasp_pb2_grpc.GraspServiceStub(channel)
        with pytest.raises(grpc.RpcError) as err:
            stub.GetPlan(grasp_pb2.GetPlanRequest(request_id="never-planned"), timeout=10)
        assert err.value.code() == grpc.StatusCode.NOT_FOUND
        assert "never-planned" in err.value.details()
        with pytest.raises(grpc.RpcError) as err:
            stub.GetPlan(grasp_pb2.GetPlanRequest(), timeout=10)
        assert err.value.code() == grpc.StatusCode.INVALID_ARGUMENT
        assert [v.field for v in field_violations(err.value)] == ["request_id"]
        posted = httpx.post(f"{stack.http_url}/v1/grasps", json=_body("inspire"), timeout=60,
                            headers={"x-request-id": "grpc-get-1"}).json()
        kept = stub.GetPlan(grasp_pb2.GetPlanRequest(request_id="grpc-get-1"), timeout=10)
        assert kept.hand == "inspire" and not kept.HasField("request")
        assert [g.grasp_type for g in kept.plan.grasps] == [
            g["grasp_type"] for g in posted["grasps"]]
        assert kept.planned_at.seconds > 1_700_000_000
        full = stub.GetPlan(grasp_pb2.GetPlanRequest(request_id="grpc-get-1",
                                                     include_request=True), timeout=10)
        assert full.request.hand == "inspire" and full.request.interface.cgrs.contact_points_m.data


def test_the_plans_command_lists_plans_and_writes_a_viewer(stack: Stack, tmp_path: Path) -> None:
    httpx.post(f"{stack.http_url}/v1/grasps", json=_body("dh3"), timeout=60,
               headers={"x-request-id": "cli-kept-1"})
    listed = subprocess.run([sys.executable, "-m", "services.cli", "plans", "--limit", "100"],
                            env=stack.env, cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert listed.returncode == 0 and "cli-kept-1" in listed.stdout
    out = tmp_path / "v.html"
    viewed = subprocess.run([sys.executable, "-m", "services.cli", "plans", "cli-kept-1",
                             "--out", str(out), "--top", "2"],
                            env=stack.env, cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert viewed.returncode == 0, viewed.stderr
    assert "cli-kept-1: dh3" in viewed.stdout and "<canvas" in out.read_text()
    replayed = subprocess.run([sys.executable, "-m", "services.cli", "plans", "cli-kept-1",
                               "--replay", "--out", str(tmp_path / "r.html")],
                              env=stack.env, cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert replayed.returncode == 0, replayed.stderr
    # The same request on the same stack: the same best grasp.
    assert "replayed cli-kept-1 as" in replayed.stdout
    assert "best grasp: unchanged" in replayed.stdout, replayed.stdout
    missing = subprocess.run([sys.executable, "-m", "services.cli", "plans", "never-planned"],
                             env=stack.env, cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert missing.returncode == 1 and "never-planned" in missing.stderr
    assert "Traceback" not in missing.stderr


def test_any_request_id_is_kept_and_named_safely(stack: Stack) -> None:
    ids = ['odd "id"/with spaces;x', "cam/viewer", "..", "x/request"]
    for rid in ids:
        assert httpx.post(f"{stack.http_url}/v1/grasps", json=_body("parallel"), timeout=60,
                          headers={"x-request-id": rid}).status_code == 200
    for rid in ids:
        kept = httpx.get(f"{stack.http_url}{plan_path(rid)}", timeout=10)
        assert kept.status_code == 200 and kept.json()["request_id"] == rid
        got = httpx.get(f"{stack.http_url}{plan_path(rid)}/request", timeout=10)
        assert grasp_pb2.PlanGraspRequest.FromString(got.content).hand == "parallel"
    # "cam/viewer" is a plan of its own, not the viewer of a plan "cam".
    assert httpx.get(f"{stack.http_url}{plan_path('cam')}", timeout=10).status_code == 404
    got = httpx.get(f"{stack.http_url}{plan_path(ids[0])}/request", timeout=10)
    assert got.headers["content-disposition"] == (
        'attachment; filename="plan-odd__id__with_spaces_x.binpb"')
