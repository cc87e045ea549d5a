"""Property-based gRPC robustness: malformed bulk arrays (any dtype, shape, byte count,
non-finite values, unknown enums) sent to the gateway's PlanGrasp, the mapper's Map and the
scorer's Score are answered with a client-error status naming a field, never INTERNAL or
UNKNOWN (a crash), and the services keep serving afterwards."""

from __future__ import annotations

from typing import Any

import grpc
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from adavlg.rich_status import field_violations
from adavlg.v1 import (
    grasp_pb2,
    grasp_pb2_grpc,
    mapper_pb2,
    mapper_pb2_grpc,
    scorer_pb2,
    scorer_pb2_grpc,
    types_pb2,
)
from services.gateway.schemas import PlanGraspIn
from tests.conftest import Stack
from tests.integration.test_interface_mode import _body

EXAMPLES = 40
# Client errors a malformed request may get; each names what was wrong.
CLIENT_ERRORS = {grpc.StatusCode.INVALID_ARGUMENT, grpc.StatusCode.NOT_FOUND,
                 grpc.StatusCode.FAILED_PRECONDITION, grpc.StatusCode.RESOURCE_EXHAUSTED,
                 grpc.StatusCode.OUT_OF_RANGE}


@st.composite
def nd_arrays(draw: st.DrawFn, rows: int) -> types_pb2.NdArray:
    """Mostly well-formed float32 [rows, 3] arrays with bad values; sometimes a wrong dtype,
    shape, byte count or an enum value beyond the contract."""
    kind = draw(st.sampled_from(["good", "good", "nonfinite", "dtype", "shape", "bytes",
                                 "enum", "huge", "empty"]))
    values = draw(st.sampled_from([0.0, 1e-9, 0.05, 1e3])) * np.random.default_rng(
        draw(st.integers(0, 2 ** 16))).normal(size=(rows, 3))
    arr = types_pb2.NdArray(dtype=types_pb2.DATA_TYPE_FLOAT32, shape=[rows, 3],
                            data=values.astype("<f4").tobytes())
    if kind == "nonfinite":
        values[0, draw(st.integers(0, 2))] = draw(st.sampled_from([np.nan, np.inf, -np.inf]))
        arr.data = values.astype("<f4").tobytes()
    elif kind == "dtype":
        arr.dtype = draw(st.sampled_from([types_pb2.DATA_TYPE_UINT8, types_pb2.DATA_TYPE_INT64,
                                          types_pb2.DATA_TYPE_BOOL,
                                          types_pb2.DATA_TYPE_FLOAT64]))
    elif kind == "shape":
        del arr.shape[:]
        arr.shape.extend(draw(st.sampled_from([[rows * 3], [rows, 3, 1], [3, rows], [-rows, -3],
                                               [rows, 0], []])))
    elif kind == "bytes":
        arr.data = arr.data[:draw(st.integers(0, max(len(arr.data) - 1, 0)))]
    elif kind == "enum":
        arr.dtype = draw(st.sampled_from([8, 99, -1]))  # type: ignore[assignment]
    elif kind == "huge":
        del arr.shape[:]
        arr.shape.extend([2 ** 40, 3])  # claims 12 TB of data it does not carry
    elif kind == "empty":
        arr = types_pb2.NdArray()
    return arr


@st.composite
def interfaces(draw: st.DrawFn) -> types_pb2.GraspInterface:
    n, k = draw(st.sampled_from([1, 20])), draw(st.sampled_from([1, 4]))
    iface = types_pb2.GraspInterface()
    iface.object.points_m.CopyFrom(draw(nd_arrays(n)))
    if draw(st.booleans()):
        iface.object.normals.CopyFrom(draw(nd_arrays(n)))
    c = iface.cgrs
    for field in ("contact_points_m", "approaches", "baselines"):
        getattr(c, field).CopyFrom(draw(nd_arrays(k)))
    widths = np.full(k, draw(st.sampled_from([0.03, -1.0, np.nan])), "<f4")
    c.widths_m.CopyFrom(types_pb2.NdArray(dtype=types_pb2.DATA_TYPE_FLOAT32, shape=[k],
                                          data=widths.tobytes()))
    c.contact_probabilities.CopyFrom(types_pb2.NdArray(
        dtype=types_pb2.DATA_TYPE_FLOAT32, shape=[k], data=np.full(k, 0.5, "<f4").tobytes()))
    return iface


def _expect_client_error_or_ok(call: Any, request: Any) -> None:
    try:
        call(request, timeout=60)
    except grpc.RpcError as exc:
        assert exc.code() in CLIENT_ERRORS, (exc.code(), exc.details())
        if exc.code() == grpc.StatusCode.INVALID_ARGUMENT:
            assert [v.field for v in field_violations(exc)], exc.details()


def test_malformed_arrays_never_crash_a_service(stack: Stack) -> None:
    gateway = grpc.insecure_channel(stack.grpc_target("gateway"))
    mapper = grpc.insecure_channel(stack.grpc_target("mapper"))
    scorer = grpc.insecure_channel(stack.grpc_target("scorer"))
    plan = grasp_pb2_grpc.GraspServiceStub(gateway).PlanGrasp
    map_ = mapper_pb2_grpc.MapperServiceStub(mapper).Map
    score = scorer_pb2_grpc.ScorerServiceStub(scorer).Score

    @given(iface=interfaces(), hand=st.sampled_from(["parallel", "allegro"]),
           scene=st.one_of(st.none(), nd_arrays(10)), mode=st.sampled_from([0, 1, 1, 1, 7]))
    @settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))
    def fuzz(iface: types_pb2.GraspInterface, hand: str, scene: types_pb2.NdArray | None,
             mode: int) -> None:
        request = grasp_pb2.PlanGraspRequest(hand=hand, mode=mode, interface=iface)  # type: ignore[arg-type]
        if scene is not None:
            request.scene_points_m.CopyFrom(scene)
        _expect_client_error_or_ok(plan, request)
        mapped = mapper_pb2.MapRequest(hand=hand, interface=iface)
        if scene is not None:
            mapped.scene_points_m.CopyFrom(scene)
        _expect_client_error_or_ok(map_, mapped)
        candidate = types_pb2.HandGrasp(hand=hand, grasp_type="Prismatic_2_Finger"
                                        if hand == "parallel" else "Large_Diameter",
                                        width_m=0.04)
        candidate.base_pose.orientation.w = 1.0
        _expect_client_error_or_ok(score, scorer_pb2.ScoreRequest(
            hand=hand, object=iface.object, candidates=[candidate]))

    try:
        fuzz()
        # Still serving: a well-formed request after the fuzzing is planned.
        answer = plan(PlanGraspIn.model_validate(_body("parallel")).to_proto(), timeout=60)
        assert answer.grasps
    finally:
        for channel in (gateway, mapper, scorer):
            channel.close()
