"""The whole stack as real processes on loopback, started by `adavlg up`."""

from __future__ import annotations

import grpc
import httpx
import pytest
from grpc_health.v1 import health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection_pb2, reflection_pb2_grpc

from adavlg.v1 import (
    mapper_pb2,
    mapper_pb2_grpc,
    perception_pb2,
    perception_pb2_grpc,
    tracker_pb2,
    tracker_pb2_grpc,
    types_pb2,
)
from services.runtime.config import GRPC_SERVICE_NAMES, SERVICE_NAMES
from services.runtime.errors import violations_from_rpc_error
from tests.conftest import Stack


@pytest.mark.parametrize("name", SERVICE_NAMES)
def test_every_service_is_serving_overall_and_by_name(stack: Stack, name: str) -> None:
    with grpc.insecure_channel(stack.grpc_target(name)) as ch:
        stub = health_pb2_grpc.HealthStub(ch)
        for service in ("", GRPC_SERVICE_NAMES[name]):
            resp = stub.Check(health_pb2.HealthCheckRequest(service=service), timeout=2)
            assert resp.status == health_pb2.HealthCheckResponse.SERVING
        with pytest.raises(grpc.RpcError) as err:
            stub.Check(health_pb2.HealthCheckRequest(service="adavlg.v1.Nope"), timeout=2)
        assert err.value.code() == grpc.StatusCode.NOT_FOUND


def test_reflection_lists_the_service(stack: Stack) -> None:
    with grpc.insecure_channel(stack.grpc_target("mapper")) as ch:
        stub = reflection_pb2_grpc.ServerReflectionStub(ch)
        responses = stub.ServerReflectionInfo(
            iter([reflection_pb2.ServerReflectionRequest(list_services="")]), timeout=2)
        names = {s.name for r in responses for s in r.list_services_response.service}
    assert "adavlg.v1.MapperService" in names and "grpc.health.v1.Health" in names


def test_readyz_is_200_with_every_backend(stack: Stack) -> None:
    resp = httpx.get(f"{stack.http_url}/readyz", timeout=5)
    assert resp.status_code == 200
    assert set(resp.json()["backends"].values()) == {"SERVING"}


def test_track_names_a_missing_init_and_target(stack: Stack) -> None:
    with grpc.insecure_channel(stack.grpc_target("tracker")) as ch:
        stub = tracker_pb2_grpc.TrackerServiceStub(ch)
        with pytest.raises(grpc.RpcError) as err:
            list(stub.Track(iter([tracker_pb2.TrackRequest(frame=tracker_pb2.TrackFrame())]),
                            timeout=5))
        assert err.value.code() == grpc.StatusCode.INVALID_ARGUMENT
        assert [v.field for v in violations_from_rpc_error(err.value)] == ["init"]
        init = tracker_pb2.TrackInit(scene_id="abc")
        with pytest.raises(grpc.RpcError) as err:
            list(stub.Track(iter([tracker_pb2.TrackRequest(init=init)]), timeout=5))
    assert err.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert [v.field for v in violations_from_rpc_error(err.value)] == ["init.target.points_m"]
    assert "gateway" in err.value.details()


def test_ground_names_a_missing_or_expired_scene(stack: Stack) -> None:
    with grpc.insecure_channel(stack.grpc_target("perception")) as ch:
        stub = perception_pb2_grpc.PerceptionServiceStub(ch)
        with pytest.raises(grpc.RpcError) as err:
            stub.Ground(perception_pb2.GroundRequest(object_phrase="the mug"), timeout=5)
        assert err.value.code() == grpc.StatusCode.INVALID_ARGUMENT
        assert [v.field for v in violations_from_rpc_error(err.value)] == ["scene_id"]
        with pytest.raises(grpc.RpcError) as err:
            stub.Ground(perception_pb2.GroundRequest(scene_id="gone", object_phrase="the mug"),
                        timeout=5)
    assert err.value.code() == grpc.StatusCode.NOT_FOUND
    assert "perceive again" in err.value.details()


def _map_request(points: types_pb2.NdArray) -> mapper_pb2.MapRequest:
    req = mapper_pb2.MapRequest(hand="parallel")
    req.interface.object.points_m.CopyFrom(points)
    return req


def test_malformed_ndarray_is_invalid_argument_naming_the_field(stack: Stack) -> None:
    bad_length = types_pb2.NdArray(data=b"\0" * 10, dtype=types_pb2.DATA_TYPE_FLOAT32,
                                   shape=[2, 3])
    bad_dtype = types_pb2.NdArray(data=b"\0" * 24, dtype=99, shape=[2, 3])
    with grpc.insecure_channel(stack.grpc_target("mapper")) as ch:
        stub = mapper_pb2_grpc.MapperServiceStub(ch)
        for arr, field in ((bad_length, "interface.object.points_m.data"),
                           (bad_dtype, "interface.object.points_m.dtype")):
            with pytest.raises(grpc.RpcError) as err:
                stub.Map(_map_request(arr), timeout=5)
            assert err.value.code() == grpc.StatusCode.INVALID_ARGUMENT
            assert field in [v.field for v in violations_from_rpc_error(err.value)]


def test_oversized_http_body_is_413_problem_json(stack: Stack) -> None:
    resp = httpx.post(f"{stack.http_url}/v1/grasps", content=b"0" * (9 * 1024 * 1024),
                      headers={"content-type": "application/json"}, timeout=10)
    assert resp.status_code == 413
    assert resp.headers["content-type"] == "application/problem+json"
    assert resp.json()["request_id"] == resp.headers["x-request-id"]


def test_request_id_comes_back_in_response_and_logs(stack: Stack) -> None:
    rid = "it-req-7f3a9c"
    resp = httpx.get(f"{stack.http_url}/v1/hands", headers={"x-request-id": rid}, timeout=10)
    assert resp.status_code == 200
    assert resp.headers["x-request-id"] == rid
    # The gateway logs it and forwards it to the mapper, which logs it too.
    assert rid in stack.log_text("gateway")
    assert rid in stack.log_text("mapper")
    rid2 = "it-grpc-51c0"
    with grpc.insecure_channel(stack.grpc_target("mapper")) as ch:
        _, call = mapper_pb2_grpc.MapperServiceStub(ch).ListHands.with_call(
            mapper_pb2.ListHandsRequest(), timeout=5, metadata=(("x-request-id", rid2),))
    assert ("x-request-id", rid2) in tuple(call.trailing_metadata())


def test_metrics_are_exposed(stack: Stack) -> None:
    httpx.get(f"{stack.http_url}/healthz", timeout=5)
    text = httpx.get(f"{stack.http_url}/metrics/", timeout=5, follow_redirects=True).text
    assert "adavlg_http_latency_seconds" in text
    port = stack.env["ADAVLG_MAPPER_METRICS_PORT"]
    text = httpx.get(f"http://127.0.0.1:{port}/metrics", timeout=5).text
    assert 'adavlg_rpc_latency_seconds_count{method="/adavlg.v1.MapperService/' in text
