"""``GraspClient``: the robot-side SDK over the gateway's HTTP API and gRPC ``GraspService``.

Depends only on grpcio, protobuf, numpy and httpx so it installs on a robot PC.
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import grpc
import httpx
import numpy as np
from grpc_health.v1 import health_pb2, health_pb2_grpc

from adavlg.codecs import matrix_to_pose, poses_to_matrices, to_ndarray, vec3
from adavlg.rich_status import field_violations
from adavlg.v1 import grasp_pb2, grasp_pb2_grpc, types_pb2

MAX_MESSAGE_BYTES = 64 * 1024 * 1024
_RANKING = {types_pb2.RANKING_CGR_PROBABILITY: "cgr_probability",
            types_pb2.RANKING_SCORER: "scorer", types_pb2.RANKING_UNSPECIFIED: "unspecified",
            types_pb2.RANKING_CGR_TYPE_PRIOR: "cgr_type_prior",
            types_pb2.RANKING_SCORER_TYPE_PRIOR: "scorer_type_prior"}


class AdavlgError(RuntimeError):
    """An error answered by the gateway (HTTP problem+json or gRPC status)."""

    def __init__(self, status: int | str, detail: str, request_id: str = "",
                 errors: Sequence[dict[str, str]] = ()) -> None:
        self.status = status
        self.detail = detail
        self.request_id = request_id
        self.errors = list(errors)
        fields = "; ".join(f"{e['field']}: {e['description']}" for e in self.errors)
        super().__init__(f"{status}: {detail}" + (f" [{fields}]" if fields else "")
                         + (f" (request_id {request_id})" if request_id else ""))


@dataclass(frozen=True)
class Readiness:
    ready: bool
    down: list[str]
    backends: dict[str, str]


@dataclass
class PlanResult:
    """Grasps of one plan as numpy arrays (best first), plus the raw messages."""

    request_id: str
    ranking: str
    hand: str
    grasp_types: list[str]
    T_world_base: np.ndarray  # [K, 4, 4]
    T_world_pregrasp: np.ndarray  # [K, 4, 4]
    joint_names: list[str]
    joint_positions: np.ndarray  # [K, n_joints], rad or m
    scores: np.ndarray  # [K]
    widths_m: np.ndarray  # [K]
    stage_ms: dict[str, float]
    total_ms: float
    grasps: list[types_pb2.HandGrasp] = field(repr=False)
    scene_id: str = ""
    target_instance_id: int = 0
    empty_reason: str = ""

    def __len__(self) -> int:
        return len(self.grasps)

    @classmethod
    def from_proto(cls, r: grasp_pb2.PlanGraspResponse, hand: str) -> PlanResult:
        gs = list(r.grasps)
        n_j = len(gs[0].joint_names) if gs else 0
        return cls(
            request_id=r.request_id, ranking=_RANKING.get(r.ranking, "unspecified"), hand=hand,
            grasp_types=[g.grasp_type for g in gs],
            T_world_base=poses_to_matrices([g.base_pose for g in gs], "grasps[{}].base_pose"),
            T_world_pregrasp=poses_to_matrices([g.pregrasp_pose for g in gs],
                                               "grasps[{}].pregrasp_pose"),
            joint_names=list(gs[0].joint_names) if gs else [],
            joint_positions=np.array([list(g.joint_positions) for g in gs],
                                     dtype=np.float64).reshape(len(gs), n_j),
            scores=np.array([g.score for g in gs]), widths_m=np.array([g.width_m for g in gs]),
            stage_ms=dict(r.timings.stage_ms), total_ms=r.timings.total_ms, grasps=gs,
            scene_id=r.scene_id, target_instance_id=r.target.instance_id,
            empty_reason=r.empty_reason)


def cgr_array(contact_points_m: np.ndarray, approaches: np.ndarray, baselines: np.ndarray,
              widths_m: np.ndarray, contact_probabilities: np.ndarray | None = None,
              ) -> types_pb2.ContactGraspArray:
    """Pack N CGRs (world frame) into the contract's bulk form."""
    n = len(widths_m)
    probs = np.ones(n) if contact_probabilities is None else contact_probabilities
    return types_pb2.ContactGraspArray(
        contact_points_m=to_ndarray(np.asarray(contact_points_m, np.float32).reshape(n, 3)),
        approaches=to_ndarray(np.asarray(approaches, np.float32).reshape(n, 3)),
        baselines=to_ndarray(np.asarray(baselines, np.float32).reshape(n, 3)),
        widths_m=to_ndarray(np.asarray(widths_m, np.float32).reshape(n)),
        contact_probabilities=to_ndarray(np.asarray(probs, np.float32).reshape(n)))


def camera_view(depth_m: np.ndarray, K: np.ndarray, T_world_camera: np.ndarray,
                rgb: np.ndarray | None = None, instance_mask: np.ndarray | None = None,
                camera_id: str = "") -> types_pb2.CameraView:
    """One calibrated view for the contract.

    ``depth_m``: float32 [H, W] metres (0/NaN = missing); ``K``: 3x3 pinhole intrinsics in
    pixels; ``T_world_camera``: 4x4 pose of the OpenCV camera frame (x right, y down,
    z forward); ``rgb``: uint8 [H, W, 3]; ``instance_mask``: uint16 [H, W], 0 = background.
    """
    depth = np.asarray(depth_m, np.float32)
    h, w = depth.shape
    view = types_pb2.CameraView(
        camera_id=camera_id, depth=to_ndarray(depth),
        intrinsics=types_pb2.Intrinsics(fx=float(K[0][0]), fy=float(K[1][1]), cx=float(K[0][2]),
                                        cy=float(K[1][2]), width=w, height=h),
        camera_to_world=matrix_to_pose(np.asarray(T_world_camera, np.float64)))
    if rgb is not None:
        view.color.rgb.CopyFrom(to_ndarray(np.asarray(rgb, np.uint8)))
    if instance_mask is not None:
        view.instance_mask.CopyFrom(to_ndarray(np.asarray(instance_mask, np.uint16)))
    return view


def _raise_for_problem(resp: httpx.Response) -> None:
    if resp.is_success:
        return
    try:
        body = resp.json()
    except ValueError:
        body = {"detail": resp.text}
    raise AdavlgError(resp.status_code, body.get("detail", ""), body.get("request_id", ""),
                      body.get("errors", []))


class GraspClient:
    """Client of one adavlg gateway: ``http_url`` (FastAPI) and ``grpc_target`` (GraspService)."""

    def __init__(self, http_url: str = "http://127.0.0.1:8080",
                 grpc_target: str = "127.0.0.1:50050", timeout_s: float = 30.0) -> None:
        self.http_url = http_url.rstrip("/")
        self.grpc_target = grpc_target
        self.timeout_s = timeout_s
        self._http = httpx.Client(base_url=self.http_url, timeout=timeout_s)
        self._channel = grpc.insecure_channel(grpc_target, options=[
            ("grpc.max_receive_message_length", MAX_MESSAGE_BYTES),
            ("grpc.max_send_message_length", MAX_MESSAGE_BYTES)])
        self._grasp = grasp_pb2_grpc.GraspServiceStub(self._channel)
        self._health = health_pb2_grpc.HealthStub(self._channel)

    def close(self) -> None:
        self._http.close()
        self._channel.close()

    def __enter__(self) -> GraspClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- health ------------------------------------------------------------------------------
    def healthz(self) -> bool:
        """HTTP liveness of the gateway."""
        try:
            return self._http.get("/healthz", timeout=2.0).status_code == 200
        except httpx.HTTPError:
            return False

    def readyz(self) -> Readiness:
        """HTTP readiness: every backend SERVING, and which are not."""
        resp = self._http.get("/readyz", timeout=5.0)
        body = resp.json()
        return Readiness(resp.status_code == 200, list(body.get("down", [])),
                         dict(body.get("backends", {})))

    def grpc_health(self, service: str = "") -> str:
        """gRPC health of the gateway ('' = the server, or 'adavlg.v1.GraspService')."""
        resp = self._health.Check(health_pb2.HealthCheckRequest(service=service), timeout=2.0)
        return health_pb2.HealthCheckResponse.ServingStatus.Name(resp.status)

    def wait_ready(self, timeout_s: float = 60.0) -> Readiness:
        """Poll readiness until ready or the timeout; returns the last answer."""
        deadline = time.monotonic() + timeout_s
        last = Readiness(False, [], {})
        while time.monotonic() < deadline:
            try:
                last = self.readyz()
                if last.ready:
                    return last
            except httpx.HTTPError:
                pass
            time.sleep(0.25)
        return last

    # --- hands -------------------------------------------------------------------------------
    def list_hands(self) -> list[dict[str, Any]]:
        resp = self._http.get("/v1/hands")
        _raise_for_problem(resp)
        return resp.json()

    def get_hand(self, name: str) -> dict[str, Any]:
        """A hand's description including its URDF (``urdf``) and spec (``spec_yaml``)."""
        resp = self._http.get(f"/v1/hands/{name}")
        _raise_for_problem(resp)
        return resp.json()

    def grasp_types(self) -> list[dict[str, Any]]:
        resp = self._http.get("/v1/grasp-types")
        _raise_for_problem(resp)
        return resp.json()

    # --- planning ----------------------------------------------------------------------------
    def plan_request(self, request: grasp_pb2.PlanGraspRequest,
                     request_id: str | None = None) -> PlanResult:
        """Send a prepared ``PlanGraspRequest`` over gRPC."""
        rid = request_id or uuid.uuid4().hex
        try:
            resp = self._grasp.PlanGrasp(request, timeout=self.timeout_s,
                                         metadata=(("x-request-id", rid),))
        except grpc.RpcError as exc:
            raise AdavlgError(exc.code().name, exc.details() or "", rid,
                              _violations(exc)) from exc
        return PlanResult.from_proto(resp, request.hand)

    def plan(
        self, views: Sequence[types_pb2.CameraView], hand: str, *,
        target_instance: int | None = None, target_pixel: tuple[int, int, int] | None = None,
        workspace_m: tuple[Sequence[float], Sequence[float]] | None = None,
        grasp_types: Sequence[str] = (), max_candidates: int = 0,
        approach_cone_axis: Sequence[float] | None = None, max_approach_angle_deg: float = 0.0,
        request_id: str | None = None,
    ) -> PlanResult:
        """Mode ``cluttered``: calibrated RGB-D views -> ranked grasps for ``hand``.

        Build views with ``camera_view``. ``target_pixel`` is (view_index, u, v); without a
        target every object in the scene is a candidate.
        """
        req = grasp_pb2.PlanGraspRequest(hand=hand, mode=grasp_pb2.GRASP_MODE_CLUTTERED,
                                         views=list(views))
        if target_instance is not None:
            req.target.instance_id = target_instance
        elif target_pixel is not None:
            i, u, v = target_pixel
            req.target.pixel.CopyFrom(types_pb2.PixelTarget(view_index=i, u=u, v=v))
        if workspace_m is not None:
            req.workspace.min_m.CopyFrom(vec3(workspace_m[0]))
            req.workspace.max_m.CopyFrom(vec3(workspace_m[1]))
        _constrain(req.constraints, grasp_types, max_candidates, approach_cone_axis,
                   max_approach_angle_deg)
        return self.plan_request(req, request_id)

    def plan_interface(
        self, hand: str, object_points_m: np.ndarray, cgrs: types_pb2.ContactGraspArray, *,
        object_normals: np.ndarray | None = None, scene_points_m: np.ndarray | None = None,
        table_z_m: float | None = None, grasp_types: Sequence[str] = (),
        max_candidates: int = 0, approach_cone_axis: Sequence[float] | None = None,
        max_approach_angle_deg: float = 0.0, request_id: str | None = None,
    ) -> PlanResult:
        """Mode ``interface``: object cloud + CGRs (world frame) -> ranked hand grasps."""
        req = grasp_pb2.PlanGraspRequest(hand=hand, mode=grasp_pb2.GRASP_MODE_INTERFACE)
        req.interface.object.points_m.CopyFrom(to_ndarray(np.asarray(object_points_m,
                                                                      np.float32)))
        if object_normals is not None:
            req.interface.object.normals.CopyFrom(to_ndarray(np.asarray(object_normals,
                                                                         np.float32)))
        req.interface.cgrs.CopyFrom(cgrs)
        if scene_points_m is not None:
            req.scene_points_m.CopyFrom(to_ndarray(np.asarray(scene_points_m, np.float32)))
        if table_z_m is not None:
            req.table_z_m = table_z_m
        _constrain(req.constraints, grasp_types, max_candidates, approach_cone_axis,
                   max_approach_angle_deg)
        return self.plan_request(req, request_id)


def _constrain(c: types_pb2.GraspConstraints, grasp_types: Sequence[str], max_candidates: int,
               approach_cone_axis: Sequence[float] | None, max_approach_angle_deg: float) -> None:
    c.grasp_types.extend(grasp_types)
    c.max_candidates = max_candidates
    if approach_cone_axis is not None:
        c.approach_cone_axis.CopyFrom(vec3(approach_cone_axis))
        c.max_approach_angle_deg = max_approach_angle_deg


def _violations(exc: grpc.RpcError) -> list[dict[str, str]]:
    return [{"field": v.field, "description": v.description} for v in field_violations(exc)]
