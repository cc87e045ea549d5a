"""Gateway request checks: empty results say why, refused input names the client's field,
and nothing a client sends is dropped. The mapper runs in-process (its real core, no gRPC);
perception and the scorer are stand-ins that record their calls."""

from __future__ import annotations

import asyncio
import io
import json
from collections.abc import Iterator
from types import SimpleNamespace

import grpc
import numpy as np
import pytest
from fastapi.testclient import TestClient

from adavlg.codecs import InvalidArgumentError, to_ndarray
from adavlg.v1 import grasp_pb2, mapper_pb2, perception_pb2, scorer_pb2, types_pb2
from services.gateway.app import create_app
from services.gateway.backends import Backends
from services.gateway.orchestrator import GraspPlanner
from services.gateway.schemas import GraspInterfaceIn, PlanGraspIn, interface_to_proto
from services.mapper.server import run_map
from services.runtime.config import ConfigError
from services.runtime.errors import FieldViolation, NotFoundError, to_rpc_status
from tests.boxes import BOX_SIZE_M, box_cgrs, box_surface

BUILTIN = {"parallel", "dh3", "allegro", "inspire"}


def _rpc_error(exc: Exception) -> grpc.aio.AioRpcError:
    """``exc`` as a backend would send it: code, message and rich field violations."""
    st = to_rpc_status(exc)
    return grpc.aio.AioRpcError(st.code, grpc.aio.Metadata(),
                                grpc.aio.Metadata(*st.trailing_metadata), st.details)


class _Mapper:
    async def Map(self, request: mapper_pb2.MapRequest, **_: object) -> mapper_pb2.MapResponse:
        return run_map(request)

    async def GetHand(self, request: mapper_pb2.GetHandRequest,
                      **_: object) -> mapper_pb2.GetHandResponse:
        if request.name not in BUILTIN:
            raise _rpc_error(NotFoundError(f"unknown hand '{request.name}'"))
        return mapper_pb2.GetHandResponse(hand=types_pb2.HandInfo(name=request.name))


class _Scorer:
    def __init__(self, error: Exception | None = None) -> None:
        self.error = error

    async def Score(self, request: scorer_pb2.ScoreRequest,
                    **_: object) -> scorer_pb2.ScoreResponse:
        if self.error is not None:
            raise _rpc_error(self.error)
        n = len(request.candidates)
        return scorer_pb2.ScoreResponse(stability=to_ndarray(np.full(n, 0.6, np.float32)),
                                        contact_counts=to_ndarray(np.zeros(n, np.int32)))


class _Perception:
    def __init__(self, error: Exception | None = None) -> None:
        self.calls = 0
        self.error = error

    async def Perceive(self, request: perception_pb2.PerceiveRequest,
                       **_: object) -> perception_pb2.PerceiveResponse:
        self.calls += 1
        if self.error is not None:
            raise _rpc_error(self.error)
        return perception_pb2.PerceiveResponse(empty_reason="no object above the table")


def _planner(scorer: _Scorer | None = None,
             perception: _Perception | None = None) -> GraspPlanner:
    return GraspPlanner(SimpleNamespace(  # type: ignore[arg-type]
        mapper=_Mapper(), scorer=scorer or _Scorer(), perception=perception or _Perception()))


def _plan(planner: GraspPlanner, request: grasp_pb2.PlanGraspRequest,
          ) -> grasp_pb2.PlanGraspResponse:
    return asyncio.run(planner.plan(request))


def _interface(cgrs: int = 40, points: np.ndarray | None = None,
               normals: bool = True) -> types_pb2.GraspInterface:
    pts, nrm = box_surface(BOX_SIZE_M, spacing_m=0.01)
    c = box_cgrs(BOX_SIZE_M, n_per_pair=5)
    obj: dict = {"points_m": (pts if points is None else points).tolist()}
    if normals:
        obj["normals"] = nrm.tolist()
    return interface_to_proto(GraspInterfaceIn(object=obj, cgrs=[
        {"contact_point_m": p.tolist(), "approach": a.tolist(), "baseline": b.tolist(),
         "width_m": float(w)} for p, a, b, w in zip(c["p"], c["a"], c["b"], c["w"],
                                                     strict=True)][:cgrs]))


def _iface_request(**kw: object) -> grasp_pb2.PlanGraspRequest:
    req = grasp_pb2.PlanGraspRequest(hand="dh3", mode=grasp_pb2.GRASP_MODE_INTERFACE, **kw)
    if not req.HasField("interface"):
        req.interface.CopyFrom(_interface())
    return req


def _view(width: int = 4, height: int = 4) -> types_pb2.CameraView:
    v = types_pb2.CameraView(intrinsics=types_pb2.Intrinsics(
        fx=100, fy=100, cx=2, cy=2, width=width, height=height))
    v.depth.CopyFrom(to_ndarray(np.full((height, width), 0.5, np.float32)))
    v.camera_to_world.orientation.w = 1.0
    return v


_VIEW = {"intrinsics": {"fx": 100.0, "fy": 100.0, "cx": 2.0, "cy": 2.0, "width": 4,
                        "height": 4},
         "camera_to_world": {"position_m": [0, 0, 0.6], "orientation_xyzw": [0, 0, 0, 1]}}


def _cluttered(**kw: object) -> grasp_pb2.PlanGraspRequest:
    return grasp_pb2.PlanGraspRequest(hand="dh3", mode=grasp_pb2.GRASP_MODE_CLUTTERED,
                                      views=[_view()], **kw)


def _field_of(err: pytest.ExceptionInfo[InvalidArgumentError]) -> list[str]:
    return [v.field for v in err.value.violations]


# 1 + 5. Empty interface-mode results say why.

def test_the_box_interface_plans_grasps() -> None:
    assert _plan(_planner(), _iface_request(table_z_m=0.0)).grasps


@pytest.mark.parametrize(("kw", "reason"), [
    ({"interface": _interface(cgrs=0)}, "interface.cgrs is empty"),
    ({"table_z_m": 1.0}, "collide with the table (table_z_m 1.0 m)"),
    ({"interface": types_pb2.GraspInterface(
        object=_interface().object, cgrs=_interface().cgrs, grasp_types=["pose1"]),
      "constraints": types_pb2.GraspConstraints(grasp_types=["pose2"])},
     "no grasp type left"),
    ({"constraints": types_pb2.GraspConstraints(grasp_types=["pose4"], min_width_m=0.09,
                                                max_width_m=0.1)},
     "rejected by the constraints"),
])
def test_an_empty_interface_result_says_why(kw: dict, reason: str) -> None:
    response = _plan(_planner(), _iface_request(**kw))
    assert not response.grasps
    assert reason in response.empty_reason


# 2. The scorer's object fields are the client's interface.object fields.

def test_scorer_object_violations_name_the_interface_object() -> None:
    scorer = _Scorer(InvalidArgumentError.single("object.normals", "required with < 3 points"))
    with pytest.raises(InvalidArgumentError) as err:
        _plan(_planner(scorer), _iface_request(interface=_interface(normals=False),
                                               table_z_m=0.0))
    assert _field_of(err) == ["interface.object.normals"]


# 3. A pixel target is checked before perception runs.

@pytest.mark.parametrize(("pixel", "field"), [
    ({"view_index": 9, "u": 1, "v": 1}, "target.pixel.view_index"),
    ({"view_index": 0, "u": 5000, "v": 1}, "target.pixel.u"),
    ({"view_index": 0, "u": 1, "v": 4}, "target.pixel.v"),
])
def test_a_pixel_target_out_of_range_is_refused_before_perception(pixel: dict,
                                                                  field: str) -> None:
    perception = _Perception()
    with pytest.raises(InvalidArgumentError) as err:
        _plan(_planner(perception=perception), _cluttered(
            target=types_pb2.TargetSelector(pixel=types_pb2.PixelTarget(**pixel))))
    assert _field_of(err) == [field] and perception.calls == 0


def test_an_instance_target_in_an_empty_scene_says_it_matched_nothing() -> None:
    response = _plan(_planner(), _cluttered(target=types_pb2.TargetSelector(instance_id=3)))
    assert not response.grasps
    assert "no object above the table" in response.empty_reason
    assert "target.instance_id 3" in response.empty_reason


# 4. Input a mode does not use, or an undefined enum, is refused.

@pytest.mark.parametrize(("request_", "fields"), [
    (_iface_request(views=[_view()], workspace=types_pb2.Workspace(),
                    target=types_pb2.TargetSelector(instance_id=1)),
     {"views", "target", "workspace"}),
    (_cluttered(interface=types_pb2.GraspInterface(grasp_types=["pose1"]), table_z_m=0.0,
                scene_points_m=to_ndarray(np.zeros((2, 3), np.float32))),
     {"interface", "table_z_m", "scene_points_m"}),
    (_cluttered(instruction="pour"), {"instruction"}),
])
def test_fields_of_another_mode_are_refused_naming_them(request_: grasp_pb2.PlanGraspRequest,
                                                       fields: set[str]) -> None:
    perception = _Perception()
    with pytest.raises(InvalidArgumentError) as err:
        _plan(_planner(perception=perception), request_)
    assert set(_field_of(err)) == fields and perception.calls == 0
    assert "mode '" in str(err.value)


def test_an_undefined_reasoner_backend_is_refused() -> None:
    req = _cluttered()
    req.reasoner_backend = 99  # type: ignore[assignment]
    with pytest.raises(InvalidArgumentError) as err:
        _plan(_planner(), req)
    assert _field_of(err) == ["reasoner_backend"]


def test_an_http_target_with_both_instance_and_pixel_is_refused() -> None:
    body = PlanGraspIn.model_validate({
        "hand": "dh3", "mode": "cluttered",
        "target": {"instance_id": 2, "pixel": {"view_index": 0, "u": 1, "v": 1}}})
    with pytest.raises(InvalidArgumentError) as err:
        body.to_proto()
    assert _field_of(err) == ["target"]


def test_a_json_view_with_two_colours_is_refused() -> None:
    rgb = {"dtype": "uint8", "shape": [4, 4, 3], "data_b64": ""}
    body = PlanGraspIn.model_validate({"hand": "dh3", "mode": "cluttered", "views": [
        {**_VIEW, "color_b64": "", "rgb": rgb}]})
    with pytest.raises(InvalidArgumentError) as err:
        body.to_proto()
    assert _field_of(err) == ["views[0].rgb"]


class _FakeBackends(Backends):
    def __init__(self, perception: _Perception) -> None:
        super().__init__({})
        self._perception = perception

    def open(self) -> None:
        self.perception, self.mapper, self.scorer = self._perception, _Mapper(), _Scorer()

    async def close(self) -> None:
        return None


@pytest.fixture
def perception() -> _Perception:
    return _Perception()


@pytest.fixture
def client(perception: _Perception) -> Iterator[TestClient]:
    with TestClient(create_app(backends=_FakeBackends(perception), serve_grpc=False)) as c:
        yield c


def _npy(arr: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr)
    return buf.getvalue()


def _npz(**arrays: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


_DEPTH = np.full((4, 4), 0.5, np.float32)
_RGB = np.zeros((4, 4, 3), np.uint8)
_MASK = np.ones((4, 4), np.uint16)


@pytest.mark.parametrize(("files", "field"), [
    ({"depth_0": ("d.npy", _npy(_DEPTH)), "depth_7": ("d.npy", _npy(_DEPTH))}, "depth_7"),
    ({"depth_0": ("d.npy", _npy(_DEPTH)), "color_9": ("c.png", b"png")}, "color_9"),
    ({"depth_0": ("d.npy", _npy(_DEPTH)), "mask_9": ("m.npy", _npy(_MASK))}, "mask_9"),
    ({"depth_0": ("d.npy", _npy(_DEPTH)), "arrays": ("a.npz", _npz(depth_0=_DEPTH))},
     "depth_0"),
    ({"depth_0": ("d.npy", _npy(_DEPTH)), "color_0": ("c.png", b"png"),
      "arrays": ("a.npz", _npz(rgb_0=_RGB))}, "color_0"),
    ({"mask_0": ("m.npy", _npy(_MASK)), "arrays": ("a.npz", _npz(depth_0=_DEPTH,
                                                                  mask_0=_MASK))}, "mask_0"),
    ({"arrays": ("a.npz", _npz(depth_0=_DEPTH, depth_3=_DEPTH))}, "arrays"),
])
def test_multipart_parts_that_would_be_lost_are_422_naming_the_part(
        client: TestClient, perception: _Perception, files: dict, field: str) -> None:
    request = {"hand": "dh3", "mode": "cluttered", "views": [_VIEW]}
    resp = client.post("/v1/grasps", data={"request": json.dumps(request)}, files=files)
    assert resp.status_code == 422, resp.text
    assert [e["field"] for e in resp.json()["errors"]] == [field]
    assert perception.calls == 0


def test_multipart_views_errors_found_downstream_name_the_uploaded_part(
        client: TestClient, perception: _Perception) -> None:
    perception.error = InvalidArgumentError.single("views[0].depth.shape", "expected [4, 4]")
    request = {"hand": "dh3", "mode": "cluttered", "views": [_VIEW]}
    resp = client.post("/v1/grasps", data={"request": json.dumps(request)},
                       files={"depth_0": ("d.npy", _npy(np.zeros((3, 4), np.float32)))})
    assert resp.status_code == 422, resp.text
    assert resp.json()["errors"] == [{"field": "depth_0",
                                      "description": "shape: expected [4, 4]"}]


def test_rename_fields_replaces_a_prefix_only_at_a_field_boundary() -> None:
    from services.gateway.checks import rename_fields

    out = rename_fields([FieldViolation("object.normals", "x"),
                         FieldViolation("objects", "y"), FieldViolation("candidates[0]", "z")],
                        {"object": "interface.object"})
    assert [v.field for v in out] == ["interface.object.normals", "objects", "candidates[0]"]


# 5. Startup settings and an unknown hand.

def test_an_unknown_scorer_ranking_is_refused_at_startup(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ADAVLG_GATEWAY_SCORER_RANKING", "bogus")
    with pytest.raises(ConfigError, match=r"ADAVLG_GATEWAY_SCORER_RANKING.*scorer_type_prior"):
        _planner()


def test_an_unknown_hand_is_not_found_before_perception_runs() -> None:
    perception = _Perception()
    req = _cluttered()
    req.hand = "robotiq9000"
    with pytest.raises(grpc.aio.AioRpcError) as err:
        _plan(_planner(perception=perception), req)
    assert err.value.code() == grpc.StatusCode.NOT_FOUND and perception.calls == 0
