"""``camera_view``, ``cgr_array`` and ``GraspClient.plan*`` refuse malformed input locally,
naming the argument, instead of a numpy traceback, a silent cast or a request the gateway
misreads. Nothing reaches the network: the gRPC stub fails the test if it is called."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import httpx
import numpy as np
import pytest

from adavlg.client import GraspClient, camera_view, cgr_array
from adavlg.codecs import InvalidArgumentError, from_ndarray
from adavlg.v1 import types_pb2

H_PX, W_PX = 6, 8
K_PX = np.array([[50.0, 0, 4], [0, 50.0, 3], [0, 0, 1]])
T_CAM = np.eye(4)
DEPTH_M = np.ones((H_PX, W_PX), np.float32)


def _scaled_pose() -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] *= 2.0
    return T


def _mirrored_pose() -> np.ndarray:
    return np.diag([1.0, 1.0, -1.0, 1.0])


@pytest.mark.parametrize("kwargs, message", [
    ({"depth_m": np.ones(10)}, r"depth_m: shape \[10\], expected \[H, W\]"),
    ({"depth_m": np.ones((2, 3, 4))}, r"depth_m: shape \[2, 3, 4\]"),
    ({"depth_m": np.ones((0, 4))}, r"depth_m: shape \[0, 4\]"),
    ({"depth_m": np.ones((H_PX, W_PX), np.int32)}, "depth_m: dtype int32: give float metres"),
    ({"K": np.eye(2)}, r"K: shape \[2, 2\], expected \[3, 3\]"),
    ({"K": np.arange(9.0)}, r"K: shape \[9\], expected \[3, 3\]"),
    ({"K": K_PX * np.nan}, "K: 9 non-finite"),
    ({"K": np.diag([0.0, 50.0, 1.0])}, "K: fx = 0, fy = 50 must be > 0"),
    ({"T_world_camera": np.eye(3)}, r"T_world_camera: shape \[3, 3\], expected \[4, 4\]"),
    ({"T_world_camera": np.eye(4)[:3]}, r"T_world_camera: shape \[3, 4\]"),
    ({"T_world_camera": np.full((4, 4), np.inf)}, "T_world_camera: 16 non-finite"),
    ({"T_world_camera": _scaled_pose()}, "T_world_camera: rotation block is not a rotation"),
    ({"T_world_camera": _mirrored_pose()}, "T_world_camera: rotation block is not a rotation"),
    ({"T_world_camera": np.ones((4, 4))}, r"T_world_camera: last row \[1.0, 1.0, 1.0, 1.0\]"),
    ({"rgb": np.zeros((H_PX, W_PX), np.uint8)}, r"rgb: shape \[6, 8\], expected \[6, 8, 3\]"),
    ({"rgb": np.zeros((H_PX, W_PX, 4), np.uint8)}, r"drop alpha: rgb\[..., :3\]"),
    ({"rgb": np.zeros((3, 3, 3), np.uint8)}, "rgb: .* to match depth_m"),
    ({"rgb": np.full((H_PX, W_PX, 3), 0.5)}, "rgb: dtype float64: expected integer values"),
    ({"rgb": np.full((H_PX, W_PX, 3), 300)}, r"rgb: values 300..300 outside 0..255"),
    ({"instance_mask": np.zeros((2, 2), np.uint16)}, r"instance_mask: shape \[2, 2\]"),
    ({"instance_mask": np.full((H_PX, W_PX), -1)}, "instance_mask: values -1..-1 outside"),
    ({"instance_mask": np.full((H_PX, W_PX), 70000)}, "instance_mask: values 70000..70000"),
    ({"instance_mask": np.zeros((H_PX, W_PX))}, "instance_mask: dtype float64"),
])
def test_camera_view_names_the_malformed_argument(kwargs: dict[str, Any], message: str) -> None:
    # Used to be: a numpy unpack/index error, or a silent cast (float RGB 0..1 -> all black,
    # a scaled pose -> its rotation alone, 300 -> 44, mask -1 -> 65535), sent to the gateway.
    args: dict[str, Any] = {"depth_m": DEPTH_M, "K": K_PX, "T_world_camera": T_CAM, **kwargs}
    with pytest.raises(InvalidArgumentError, match=message):
        camera_view(**args)


def test_uint16_depth_travels_as_millimetres_not_as_metres() -> None:
    # Used to be cast to float32 and so read as 700 *metres* by the gateway.
    view = camera_view(np.full((H_PX, W_PX), 700, np.uint16), K_PX, T_CAM)
    depth = from_ndarray(view.depth, "depth")
    assert depth.dtype == np.uint16 and int(depth[0, 0]) == 700


def test_well_formed_views_are_unchanged() -> None:
    T = np.eye(4)
    T[:3, 3] = (0.1, -0.2, 0.5)
    rgb = np.arange(H_PX * W_PX * 3, dtype=np.uint8).reshape(H_PX, W_PX, 3)
    mask = np.ones((H_PX, W_PX), np.int64)  # integer ids are sent as uint16
    view = camera_view(DEPTH_M.astype(np.float64), K_PX.tolist(), T, rgb=rgb,
                       instance_mask=mask, camera_id="c0")
    assert (view.intrinsics.width, view.intrinsics.height) == (W_PX, H_PX)
    assert view.intrinsics.fx == 50.0 and view.camera_to_world.position_m.z == 0.5
    assert from_ndarray(view.depth, "d").dtype == np.float32
    assert np.array_equal(from_ndarray(view.color.rgb, "c"), rgb)
    assert from_ndarray(view.instance_mask, "m").dtype == np.uint16


@pytest.mark.parametrize("kwargs, message", [
    ({"approaches": np.zeros((4, 3))}, r"approaches: shape \[4, 3\], expected \[5, 3\]"),
    ({"contact_points_m": np.zeros((5, 2))}, r"contact_points_m: shape \[5, 2\]"),
    ({"widths_m": 0.05}, r"widths_m: shape \[\], expected \[N\]"),
    ({"contact_probabilities": np.ones(3)}, r"contact_probabilities: shape \[3\]"),
    ({"baselines": [[0, 0, 1]] * 4 + [[0, 1]]}, "baselines: not an array"),
])
def test_cgr_array_names_the_array_that_disagrees(kwargs: dict[str, Any], message: str) -> None:
    # Used to be: "cannot reshape array of size 12 into shape (5,3)" or a TypeError on len().
    args: dict[str, Any] = {"contact_points_m": np.zeros((5, 3)), "approaches": np.zeros((5, 3)),
                            "baselines": np.zeros((5, 3)), "widths_m": np.full(5, 0.04),
                            **kwargs}
    with pytest.raises(InvalidArgumentError, match=message):
        cgr_array(**args)


class _NoCallStub:
    def PlanGrasp(self, *args: object, **kwargs: object) -> None:
        raise AssertionError("a malformed request reached the network")


@pytest.fixture
def client() -> Iterator[GraspClient]:
    c = GraspClient("http://127.0.0.1:9", "127.0.0.1:9")
    c._grasp = _NoCallStub()  # type: ignore[assignment]
    yield c
    c.close()


VIEW = camera_view(DEPTH_M, K_PX, T_CAM)


@pytest.mark.parametrize("kwargs, message", [
    ({"views": []}, "views: at least one view is required"),
    ({"views": VIEW}, "views: CameraView: expected a list of camera_view"),
    ({"views": [DEPTH_M]}, r"views\[0\]: ndarray: build views with camera_view"),
    ({"hand": ""}, "hand: '': expected a hand name"),
    ({"grasp_types": "Large_Diameter"}, "grasp_types: 'Large_Diameter': expected a list"),
    ({"max_candidates": -1}, r"max_candidates: -1 is outside \[0, 4294967295\]"),
    ({"max_candidates": 2.5}, "max_candidates: 2.5 is not an integer"),
    ({"target_pixel": (0, 1)}, r"target_pixel: \(0, 1\): expected \(view_index, u, v\)"),
    ({"target_pixel": (0, -1, 2)}, r"target_pixel\[1\]: -1 is outside"),
    ({"target_pixel": (1, 2, 3)}, r"target_pixel\[0\]: view index 1, but there are 1 view"),
    ({"target_pixel": (0, 1, 1), "target_instance": 2}, "target_instance or target_pixel"),
    ({"target_instance": 2**40}, "target_instance: .* is outside"),
    ({"workspace_m": ([0, 0], [1, 1])}, r"workspace_m\[0\]: shape \[2\], expected \[3\]"),
    ({"workspace_m": [0, 0, 0]}, r"workspace_m: expected \(min_xyz_m, max_xyz_m\)"),
    ({"approach_cone_axis": [0, 0]}, r"approach_cone_axis: shape \[2\]"),
    ({"approach_cone_axis": [0, 0, np.nan], "max_approach_angle_deg": 30},
     "approach_cone_axis: 1 non-finite"),
    ({"approach_cone_axis": [0, 0, 0], "max_approach_angle_deg": 30},
     "approach_cone_axis: must be a non-zero"),
    ({"approach_cone_axis": [0, 0, -1]}, r"max_approach_angle_deg: 0.0 is outside \(0, 180\]"),
    ({"max_approach_angle_deg": 45.0}, "max_approach_angle_deg: needs approach_cone_axis"),
])
def test_plan_refuses_malformed_arguments_before_sending(
        client: GraspClient, kwargs: dict[str, Any], message: str) -> None:
    # Used to be: a bare "Value out of range: -1" from protobuf, "not enough values to
    # unpack", a string of grasp types split into letters, a target_pixel silently dropped
    # for target_instance, or an approach angle silently dropped without its axis.
    args: dict[str, Any] = {"views": [VIEW], "hand": "allegro", **kwargs}
    views, hand = args.pop("views"), args.pop("hand")
    with pytest.raises(InvalidArgumentError, match=message):
        client.plan(views, hand, **args)


CGRS = cgr_array(np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3)), np.full(1, 0.04))


@pytest.mark.parametrize("kwargs, message", [
    ({"object_points_m": np.zeros((10, 2))}, r"object_points_m: shape \[10, 2\]"),
    ({"object_points_m": np.full((4, 3), np.nan)}, "object_points_m: 12 non-finite"),
    ({"object_normals": np.zeros((3, 3))}, "object_normals: 3 normals for 10 points"),
    ({"scene_points_m": np.zeros(3)}, r"scene_points_m: shape \[3\], expected \[N, 3\]"),
    ({"table_z_m": float("nan")}, "table_z_m: 1 non-finite"),
    ({"table_z_m": [0.1, 0.2]}, "table_z_m: .* expected one number"),
    ({"cgrs": {"widths_m": [0.04]}}, "cgrs: dict: build it with cgr_array"),
])
def test_plan_interface_refuses_malformed_arguments_before_sending(
        client: GraspClient, kwargs: dict[str, Any], message: str) -> None:
    args: dict[str, Any] = {"object_points_m": np.zeros((10, 3)), "cgrs": CGRS, **kwargs}
    with pytest.raises(InvalidArgumentError, match=message):
        client.plan_interface("allegro", args.pop("object_points_m"), args.pop("cgrs"), **args)


@pytest.mark.parametrize("kwargs, message", [
    ({"http_url": "127.0.0.1:8080"}, "http_url: '127.0.0.1:8080': expected http://HOST:PORT"),
    ({"grpc_target": "http://127.0.0.1:50050"}, "grpc_target: .* without http://"),
    ({"timeout_s": 0}, "timeout_s: 0: expected a finite number of seconds > 0"),
    ({"timeout_s": float("nan")}, "timeout_s: nan"),
])
def test_client_refuses_addresses_and_timeouts_it_cannot_use(
        kwargs: dict[str, Any], message: str) -> None:
    # Used to be: accepted, then "Request URL is missing an 'http://' or 'https://'
    # protocol" (httpx) at the first call, or a gRPC target that never resolves.
    with pytest.raises(InvalidArgumentError, match=message):
        GraspClient(**kwargs)


def test_get_hand_keeps_the_name_inside_the_hand_path() -> None:
    # "../grasp-types" used to fetch GET /v1/grasp-types and hand back the grasp types; an
    # empty name answered a bare "307: ".
    seen: list[str] = []

    def handler(request: httpx.Request) -> httpx.Response:
        seen.append(request.url.raw_path.decode())
        return httpx.Response(200, json={"name": "x"})

    with GraspClient() as client:
        client._http = httpx.Client(base_url=client.http_url,
                                    transport=httpx.MockTransport(handler))
        client.get_hand("../grasp-types")
        with pytest.raises(InvalidArgumentError, match="hand: '': expected a hand name"):
            client.get_hand("")
    assert seen == ["/v1/hands/..%2Fgrasp-types"]


def test_plan_request_refuses_what_is_not_a_plan_request(client: GraspClient) -> None:
    with pytest.raises(InvalidArgumentError, match="request: CameraView: expected"):
        client.plan_request(types_pb2.CameraView())  # type: ignore[arg-type]


def test_numpy_targets_and_workspaces_are_sent_like_tuples() -> None:
    # Robot code hands over numpy arrays; refusing them as "not (view_index, u, v)" would be
    # a regression from the SDK that unpacked any iterable.
    sent: list[Any] = []

    class _Capture:
        def PlanGrasp(self, request: Any, **kwargs: object) -> Any:
            sent.append(request)
            from adavlg.v1 import grasp_pb2
            return grasp_pb2.PlanGraspResponse()

    with GraspClient("http://127.0.0.1:9", "127.0.0.1:9") as c:
        c._grasp = _Capture()  # type: ignore[assignment]
        c.plan([VIEW], "allegro", target_pixel=np.array([0, 12, 7]),
               workspace_m=np.array([[-0.3, -0.3, 0.0], [0.3, 0.3, 0.4]]))
        c.plan([VIEW], "allegro", target_pixel=(0, 12, 7), workspace_m=((-0.3, -0.3, 0.0),
                                                                        (0.3, 0.3, 0.4)))
    assert sent[0] == sent[1]
    px = sent[0].target.pixel
    assert (px.view_index, px.u, px.v) == (0, 12, 7)
    assert sent[0].workspace.max_m.z == pytest.approx(0.4)
