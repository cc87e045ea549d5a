"""``GraspClient``: the robot-side SDK over the gateway's HTTP API and gRPC ``GraspService``.

Depends only on grpcio, protobuf, numpy and httpx so it installs on a robot PC.
"""

from __future__ import annotations

import math
import queue
import threading
import time
import uuid
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import quote

import grpc
import httpx
import numpy as np
from grpc_health.v1 import health_pb2, health_pb2_grpc

from adavlg.codecs import (
    InvalidArgumentError,
    matrix_to_pose,
    plan_path,
    poses_to_matrices,
    to_ndarray,
    vec3,
)
from adavlg.rich_status import field_violations
from adavlg.v1 import grasp_pb2, grasp_pb2_grpc, reasoner_pb2, tracker_pb2, types_pb2

MAX_MESSAGE_BYTES = 64 * 1024 * 1024
UINT32_MAX = 2**32 - 1
INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1
RIGID_TOL = 1e-3  # |R^T R - I| and |det R - 1| allowed in a camera pose (as codecs' quaternion)
_BODY_SNIPPET_CHARS = 200  # how much of a non-JSON answer an error quotes
_RANKING = {types_pb2.RANKING_CGR_PROBABILITY: "cgr_probability",
            types_pb2.RANKING_SCORER: "scorer", types_pb2.RANKING_UNSPECIFIED: "unspecified",
            types_pb2.RANKING_CGR_TYPE_PRIOR: "cgr_type_prior",
            types_pb2.RANKING_SCORER_TYPE_PRIOR: "scorer_type_prior"}


class AdavlgError(RuntimeError):
    """An error answered by the gateway (HTTP problem+json or gRPC status).

    ``status`` is the HTTP status (int) or the gRPC code name (str); ``errors`` the field
    violations, each ``{"field": ..., "description": ...}``, from either transport.
    """

    def __init__(self, status: int | str, detail: str, request_id: str = "",
                 errors: Sequence[dict[str, str]] = ()) -> None:
        self.status = status
        self.detail = detail
        self.request_id = request_id
        self.errors = list(errors)
        fields = "; ".join(f"{e.get('field', '')}: {e.get('description', '')}"
                           for e in self.errors)
        super().__init__(f"{status}: {detail}"
                         + (f" [{fields}]" if fields and fields != detail else "")
                         + (f" (request_id {request_id})" if request_id else ""))


class GatewayUnreachableError(AdavlgError):
    """The gateway did not answer at all (connection refused, unknown host, no route): the
    request never reached it. ``status`` is ``"UNAVAILABLE"``; the message names the address."""


@dataclass(frozen=True)
class Readiness:
    ready: bool
    down: list[str]  # backends not SERVING; ["gateway"] when the gateway did not answer
    backends: dict[str, str]
    error: str = ""  # why the gateway itself gave no readiness answer (e.g. unreachable)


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
    scorer_model_version: str = ""  # the decision model that scored them ("" = no scorer)
    # Mode functional: what the reasoner and grounding decided.
    target_object: str = ""
    functional_part: str = ""
    inferred_grasp_types: list[str] = field(default_factory=list)
    reasoning: list[dict[str, Any]] = field(default_factory=list)  # name, answer, confidence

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
            empty_reason=r.empty_reason, scorer_model_version=r.scorer_model_version,
            target_object=r.target.object, functional_part=r.target.functional_part,
            inferred_grasp_types=list(r.target.grasp_types),
            reasoning=[{"name": st.name, "answer": st.answer, "confidence": st.confidence,
                        "evidence_ids": list(st.evidence_ids)} for st in r.target.steps])


def cgr_array(contact_points_m: np.ndarray, approaches: np.ndarray, baselines: np.ndarray,
              widths_m: np.ndarray, contact_probabilities: np.ndarray | None = None,
              ) -> types_pb2.ContactGraspArray:
    """Pack N CGRs (world frame) into the contract's bulk form.

    ``contact_points_m``, ``approaches``, ``baselines``: [N, 3]; ``widths_m`` and
    ``contact_probabilities`` (default 1): [N]. Raises ``InvalidArgumentError`` naming the
    argument whose shape disagrees; values (NaN, a non-unit approach, ...) are the gateway's
    to judge, which names the CGR (``interface.cgrs[k].width_m``).
    """
    def f32(value: Any, name: str) -> np.ndarray:
        return _numeric(value, name).astype(np.float32, copy=False)

    widths = f32(widths_m, "widths_m")
    if widths.ndim != 1:
        raise InvalidArgumentError.single("widths_m", f"shape {list(widths.shape)}, expected [N]")
    n = len(widths)
    probs = (np.ones(n, np.float32) if contact_probabilities is None
             else f32(contact_probabilities, "contact_probabilities"))
    arrays = {"contact_points_m": (f32(contact_points_m, "contact_points_m"), (n, 3)),
              "approaches": (f32(approaches, "approaches"), (n, 3)),
              "baselines": (f32(baselines, "baselines"), (n, 3)),
              "widths_m": (widths, (n,)), "contact_probabilities": (probs, (n,))}
    for name, (arr, shape) in arrays.items():
        if arr.shape != shape:
            raise InvalidArgumentError.single(
                name, f"shape {list(arr.shape)}, expected {list(shape)} (N = {n} from widths_m)")
    return types_pb2.ContactGraspArray(**{name: to_ndarray(arr)
                                          for name, (arr, _) in arrays.items()})


def camera_view(depth_m: np.ndarray, K: np.ndarray, T_world_camera: np.ndarray,
                rgb: np.ndarray | None = None, instance_mask: np.ndarray | None = None,
                camera_id: str = "") -> types_pb2.CameraView:
    """One calibrated view for the contract.

    ``depth_m``: float [H, W] metres (0/NaN = missing), or uint16 [H, W] millimetres (sent
    as such); ``K``: 3x3 pinhole intrinsics in pixels; ``T_world_camera``: 4x4 rigid pose of
    the OpenCV camera frame (x right, y down, z forward); ``rgb``: uint8 [H, W, 3];
    ``instance_mask``: integer [H, W] ids in 0..65535 (sent as uint16), 0 = background.
    Raises ``InvalidArgumentError`` naming the argument (a ``ValueError``) instead of sending
    what the gateway would refuse or misread.
    """
    depth = _depth_array(depth_m)
    h, w = depth.shape
    K_px = _finite_matrix(K, "K", (3, 3))
    if not (K_px[0, 0] > 0 and K_px[1, 1] > 0):
        raise InvalidArgumentError.single("K", f"fx = {K_px[0, 0]:g}, fy = {K_px[1, 1]:g} must "
                                               "be > 0 (pixels)")
    view = types_pb2.CameraView(
        camera_id=camera_id, depth=to_ndarray(depth),
        intrinsics=types_pb2.Intrinsics(fx=float(K_px[0, 0]), fy=float(K_px[1, 1]),
                                        cx=float(K_px[0, 2]), cy=float(K_px[1, 2]), width=w,
                                        height=h),
        camera_to_world=matrix_to_pose(_rigid_pose(T_world_camera, "T_world_camera")))
    if rgb is not None:
        view.color.rgb.CopyFrom(to_ndarray(_image_array(rgb, "rgb", (h, w, 3), np.uint8)))
    if instance_mask is not None:
        view.instance_mask.CopyFrom(to_ndarray(_image_array(instance_mask, "instance_mask",
                                                            (h, w), np.uint16)))
    return view


def _numeric(value: Any, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value)
    except ValueError as exc:  # ragged nested lists
        raise InvalidArgumentError.single(name, f"not an array: {exc}") from exc
    if arr.dtype.kind not in "biuf":
        raise InvalidArgumentError.single(name, f"dtype {arr.dtype} is not numeric")
    return arr


def _float_array(value: Any, name: str, dtype: type[np.floating] = np.float64) -> np.ndarray:
    arr = _numeric(value, name).astype(dtype, copy=False)
    if not np.isfinite(arr).all():
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise InvalidArgumentError.single(name, f"{bad} non-finite value(s) (NaN/inf)")
    return arr


def _finite_matrix(value: Any, name: str, shape: tuple[int, ...]) -> np.ndarray:
    arr = _float_array(value, name)
    if arr.shape != shape:
        raise InvalidArgumentError.single(name, f"shape {list(arr.shape)}, expected "
                                                f"{list(shape)}")
    return arr


def _rigid_pose(value: Any, name: str) -> np.ndarray:
    """A finite 4x4 homogeneous matrix with a rotation block (no scale, shear or mirror)."""
    T = _finite_matrix(value, name, (4, 4))
    if np.abs(T[3] - (0.0, 0.0, 0.0, 1.0)).max() > RIGID_TOL:
        raise InvalidArgumentError.single(name, f"last row {T[3].tolist()} is not [0, 0, 0, 1]")
    R = T[:3, :3]
    if (np.abs(R.T @ R - np.eye(3)).max() > RIGID_TOL
            or abs(np.linalg.det(R) - 1.0) > RIGID_TOL):
        raise InvalidArgumentError.single(
            name, "rotation block is not a rotation (orthonormal, det +1): scaled, sheared or "
                  "mirrored")
    return T


def _depth_array(value: Any) -> np.ndarray:
    depth = _numeric(value, "depth_m")
    if depth.ndim != 2 or 0 in depth.shape:
        raise InvalidArgumentError.single("depth_m", f"shape {list(depth.shape)}, expected "
                                                     "[H, W] with H, W > 0")
    if depth.dtype == np.uint16:
        return depth  # millimetres, as the contract allows
    if depth.dtype.kind != "f":
        raise InvalidArgumentError.single(
            "depth_m", f"dtype {depth.dtype}: give float metres or uint16 millimetres")
    return depth.astype(np.float32, copy=False)


def _image_array(value: Any, name: str, shape: tuple[int, ...],
                 dtype: type[np.unsignedinteger]) -> np.ndarray:
    """An image of exactly ``shape`` whose integer values fit ``dtype`` (no silent wrap)."""
    arr = _numeric(value, name)
    if arr.shape != shape:
        hint = " (drop alpha: rgb[..., :3])" if arr.shape == (*shape[:2], 4) else ""
        raise InvalidArgumentError.single(
            name, f"shape {list(arr.shape)}, expected {list(shape)} to match depth_m{hint}")
    if arr.dtype == dtype:
        return arr
    info = np.iinfo(dtype)
    if arr.dtype.kind not in "biu":
        raise InvalidArgumentError.single(name, f"dtype {arr.dtype}: expected integer values "
                                                f"{info.min}..{info.max} ({np.dtype(dtype)})")
    if arr.size and (arr.min() < info.min or arr.max() > info.max):
        raise InvalidArgumentError.single(name, f"values {arr.min()}..{arr.max()} outside "
                                                f"{info.min}..{info.max} ({np.dtype(dtype)})")
    return arr.astype(dtype)


def _points_array(value: Any, name: str) -> np.ndarray:
    pts = _float_array(value, name, np.float32)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise InvalidArgumentError.single(name, f"shape {list(pts.shape)}, expected [N, 3]")
    return pts


def _vector3(value: Any, name: str) -> types_pb2.Vec3:
    v = _float_array(value, name)
    if v.shape != (3,):
        raise InvalidArgumentError.single(name, f"shape {list(v.shape)}, expected [3]")
    return vec3(v)


def _int_in(value: Any, name: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise InvalidArgumentError.single(name, f"{value!r} is not an integer")
    if not lo <= int(value) <= hi:
        raise InvalidArgumentError.single(name, f"{value} is outside [{lo}, {hi}]")
    return int(value)


def _items(value: Any, n: int) -> list[Any] | None:
    """The ``n`` items of a tuple, list or numpy array, or None for anything else."""
    if isinstance(value, str | bytes):
        return None
    try:
        items = list(value)
    except TypeError:
        return None
    return items if len(items) == n else None


def _hand_name(hand: Any) -> str:
    if not isinstance(hand, str) or not hand:
        raise InvalidArgumentError.single("hand", f"{hand!r}: expected a hand name such as "
                                                  "'allegro' (see list_hands())")
    return hand


def _snippet(resp: httpx.Response) -> str:
    text = " ".join(resp.text.split())
    return text[:_BODY_SNIPPET_CHARS] + ("..." if len(text) > _BODY_SNIPPET_CHARS else "")


def _raise_for_problem(resp: httpx.Response) -> None:
    """``AdavlgError`` for any non-2xx answer: problem+json as the gateway sends it, or what a
    proxy in between sent (an HTML 502, plain text, JSON that is not a problem document)."""
    if resp.is_success:
        return
    where = f"{resp.request.method} {resp.request.url}"
    try:
        body = resp.json()
    except ValueError:
        ctype = resp.headers.get("content-type", "no content-type")
        raise AdavlgError(resp.status_code, f"{where}: non-JSON answer ({ctype}): "
                          f"{_snippet(resp)}") from None
    if not isinstance(body, dict):
        raise AdavlgError(resp.status_code, f"{where}: {_snippet(resp)}")
    errors = body.get("errors")
    errors = [{"field": str(e.get("field", "")), "description": str(e.get("description", ""))}
              for e in errors if isinstance(e, dict)] if isinstance(errors, list) else []
    detail = body.get("detail", "")
    raise AdavlgError(resp.status_code, detail if isinstance(detail, str) and detail
                      else f"{where}: {_snippet(resp)}", str(body.get("request_id", "")), errors)


class GraspClient:
    """Client of one adavlg gateway: ``http_url`` (FastAPI) and ``grpc_target`` (GraspService)."""

    def __init__(self, http_url: str = "http://127.0.0.1:8080",
                 grpc_target: str = "127.0.0.1:50050", timeout_s: float = 30.0) -> None:
        if not isinstance(http_url, str) or not http_url.startswith(("http://", "https://")):
            raise InvalidArgumentError.single(
                "http_url", f"{http_url!r}: expected http://HOST:PORT (the gateway's HTTP API)")
        self._channel = grpc_channel(grpc_target, "grpc_target", "the gateway's", timeout_s)
        self.http_url = http_url.rstrip("/")
        self.grpc_target = grpc_target
        self.timeout_s = timeout_s
        self._http = httpx.Client(base_url=self.http_url, timeout=timeout_s)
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
        """HTTP readiness: every backend SERVING, and which are not.

        Raises ``GatewayUnreachableError`` when nothing answers at ``http_url`` and
        ``AdavlgError`` for an answer that is not the gateway's readiness document."""
        resp = self._request("GET", "/readyz", timeout=5.0)
        if resp.status_code not in (200, 503):
            _raise_for_problem(resp)
        body = self._json(resp)
        if not isinstance(body, dict):
            raise AdavlgError(resp.status_code, f"GET {self.http_url}/readyz: not a readiness "
                                                f"document: {_snippet(resp)}")
        return Readiness(resp.status_code == 200, list(body.get("down", [])),
                         dict(body.get("backends", {})))

    def grpc_health(self, service: str = "") -> str:
        """gRPC health of the gateway ('' = the server, or 'adavlg.v1.GraspService')."""
        return grpc_health(self._health, service, "gateway", self.grpc_target,
                           "'' or 'adavlg.v1.GraspService'")

    def wait_ready(self, timeout_s: float = 60.0) -> Readiness:
        """Poll readiness until ready or the timeout; returns the last answer (``error`` says
        why, when the gateway never answered)."""
        deadline = time.monotonic() + timeout_s
        last = Readiness(False, ["gateway"], {}, f"no answer from {self.http_url}/readyz yet")
        while time.monotonic() < deadline:
            try:
                last = self.readyz()
                if last.ready:
                    return last
            except AdavlgError as exc:
                last = Readiness(False, ["gateway"], {}, str(exc))
            time.sleep(0.25)
        return last

    # --- transport ---------------------------------------------------------------------------
    def _request(self, method: str, path: str, **kwargs: Any) -> httpx.Response:
        """One HTTP call; transport failures become ``AdavlgError`` naming the URL."""
        url = f"{self.http_url}{path}"
        try:
            return self._http.request(method, path, **kwargs)
        except httpx.TimeoutException as exc:
            timeout = kwargs.get("timeout", self.timeout_s)
            raise AdavlgError("DEADLINE_EXCEEDED", f"{method} {url}: no answer within "
                                                   f"{timeout:g} s") from exc
        except httpx.HTTPError as exc:
            raise GatewayUnreachableError(
                "UNAVAILABLE", f"gateway HTTP {url} unreachable: "
                               f"{exc or type(exc).__name__}") from exc

    def _json(self, resp: httpx.Response) -> Any:
        try:
            return resp.json()
        except ValueError:
            ctype = resp.headers.get("content-type", "no content-type")
            raise AdavlgError(resp.status_code, f"{resp.request.method} {resp.request.url}: "
                              f"expected JSON from the adavlg gateway, got {ctype}: "
                              f"{_snippet(resp)}") from None

    def _get_json(self, path: str) -> Any:
        resp = self._request("GET", path)
        _raise_for_problem(resp)
        return self._json(resp)

    def _rpc_error(self, exc: grpc.RpcError, request_id: str, timeout_s: float) -> AdavlgError:
        return rpc_error(exc, "gateway", self.grpc_target, request_id, timeout_s)

    # --- hands -------------------------------------------------------------------------------
    def list_hands(self) -> list[dict[str, Any]]:
        return self._get_json("/v1/hands")

    def get_hand(self, name: str) -> dict[str, Any]:
        """A hand's description including its URDF (``urdf``) and spec (``spec_yaml``)."""
        return self._get_json(f"/v1/hands/{quote(_hand_name(name), safe='')}")

    def grasp_types(self) -> list[dict[str, Any]]:
        return self._get_json("/v1/grasp-types")

    # --- knowledge (the reasoner's store) -----------------------------------------------------
    def add_knowledge(self, records: Sequence[dict[str, Any]]) -> dict[str, Any]:
        """Add grasp knowledge, e.g. ``[{"grasp_example": {"object": "ladle", "task": "serve",
        "functional_part": "handle", "grasp_type": "Small Diameter", "reason": "..."}}]``
        (or ``{"grasp_type": {...}}``; an ``"id"`` replaces that record). All or nothing:
        returns ``{"ids", "total_records", "request_id"}``."""
        if isinstance(records, dict) or not isinstance(records, Sequence):
            raise InvalidArgumentError.single("records", "a list of records (dicts)")
        resp = self._request("POST", "/v1/knowledge", json={"records": list(records)})
        _raise_for_problem(resp)
        return self._json(resp)

    def search_knowledge(self, query: str, kind: str = "any", top_k: int = 5,
                         ) -> list[dict[str, Any]]:
        """The knowledge records most similar to ``query``: ``[{"record", "similarity"}]``;
        ``kind``: "any", "grasp_type" or "grasp_example"."""
        if kind not in ("any", "grasp_type", "grasp_example"):
            raise InvalidArgumentError.single("kind", f"{kind!r}: any, grasp_type or "
                                                      "grasp_example")
        resp = self._request("GET", "/v1/knowledge", params={
            "query": query, "kind": kind, "top_k": _int_in(top_k, "top_k", 1, 100)})
        _raise_for_problem(resp)
        return self._json(resp)["hits"]

    # --- planning ----------------------------------------------------------------------------
    def plan_request(self, request: grasp_pb2.PlanGraspRequest,
                     request_id: str | None = None) -> PlanResult:
        """Send a prepared ``PlanGraspRequest`` over gRPC."""
        if not isinstance(request, grasp_pb2.PlanGraspRequest):
            raise InvalidArgumentError.single(
                "request", f"{type(request).__name__}: expected adavlg.v1.PlanGraspRequest")
        rid = request_id or uuid.uuid4().hex
        try:
            resp = self._grasp.PlanGrasp(request, timeout=self.timeout_s,
                                         metadata=(("x-request-id", rid),))
        except grpc.RpcError as exc:
            raise self._rpc_error(exc, rid, self.timeout_s) from exc
        return PlanResult.from_proto(resp, request.hand)

    def plan(self, views: Sequence[types_pb2.CameraView], hand: str, *,
             request_id: str | None = None, **options: Any) -> PlanResult:
        """Mode ``cluttered``: calibrated RGB-D views -> ranked grasps for ``hand``; with an
        ``instruction`` ("grasp the mug to pour water"), mode ``functional``: the target
        object, its functional part and the grasp types are inferred from it
        (``PlanResult.target_object`` and ``.reasoning`` say what was decided). ``options``
        are those of `views_request`."""
        return self.plan_request(self.views_request(views, hand, **options), request_id)

    def track(self, views: Sequence[types_pb2.CameraView], hand: str, *,
              request_id: str | None = None, **options: Any) -> TrackStream:
        """Mode ``dynamic``: plan on ``views`` as `plan` does, then keep the grasps on the
        planned object moving with it: ``stream.send(views)`` per camera frame,
        ``stream.recv()`` for each update (g_t = T_0->t g_0). Use it as a context manager."""
        return TrackStream(self._grasp, self.views_request(views, hand, **options),
                           request_id or uuid.uuid4().hex, self.timeout_s, self.grpc_target)

    def views_request(
        self, views: Sequence[types_pb2.CameraView], hand: str, *,
        target_instance: int | None = None, target_pixel: tuple[int, int, int] | None = None,
        workspace_m: tuple[Sequence[float], Sequence[float]] | None = None,
        grasp_types: Sequence[str] = (), max_candidates: int = 0,
        approach_cone_axis: Sequence[float] | None = None, max_approach_angle_deg: float = 0.0,
        instruction: str | None = None, reasoner_backend: str = "",
    ) -> grasp_pb2.PlanGraspRequest:
        """The ``PlanGraspRequest`` of `plan` and `track` (mode cluttered, or functional with
        an ``instruction``).

        Build views with ``camera_view``. ``target_pixel`` is (view_index, u, v); without a
        target every object in the scene is a candidate. ``reasoner_backend``: "" (the
        server's default), "retrieval" or "openai". Arguments the gateway would refuse
        raise ``InvalidArgumentError`` naming them before anything is sent.
        """
        try:
            views = list(views)
        except TypeError:
            raise InvalidArgumentError.single(
                "views", f"{type(views).__name__}: expected a list of camera_view(...)") from None
        if not views:
            raise InvalidArgumentError.single("views", "at least one view is required (a list "
                                                       "of camera_view(...))")
        for i, view in enumerate(views):
            if not isinstance(view, types_pb2.CameraView):
                raise InvalidArgumentError.single(
                    f"views[{i}]", f"{type(view).__name__}: build views with camera_view(...)")
        req = grasp_pb2.PlanGraspRequest(hand=_hand_name(hand),
                                         mode=grasp_pb2.GRASP_MODE_CLUTTERED, views=views)
        if instruction is not None:
            if not isinstance(instruction, str) or not instruction.strip():
                raise InvalidArgumentError.single("instruction", "a non-empty text, e.g. "
                                                                 "'grasp the mug to pour water'")
            req.mode = grasp_pb2.GRASP_MODE_FUNCTIONAL
            req.instruction = instruction
        backends = {"": 0, "retrieval": reasoner_pb2.REASONER_BACKEND_RETRIEVAL,
                    "openai": reasoner_pb2.REASONER_BACKEND_OPENAI}
        if reasoner_backend not in backends:
            raise InvalidArgumentError.single("reasoner_backend", f"{reasoner_backend!r}: one "
                                              "of '', 'retrieval', 'openai'")
        if reasoner_backend and instruction is None:
            raise InvalidArgumentError.single("reasoner_backend", "only with an instruction")
        req.reasoner_backend = backends[reasoner_backend]
        if target_instance is not None and target_pixel is not None:
            raise InvalidArgumentError.single("target_pixel", "give target_instance or "
                                                              "target_pixel, not both")
        if target_instance is not None:
            req.target.instance_id = _int_in(target_instance, "target_instance", INT32_MIN,
                                             INT32_MAX)
        elif target_pixel is not None:
            parts = _items(target_pixel, 3)
            if parts is None:
                raise InvalidArgumentError.single("target_pixel", f"{target_pixel!r}: expected "
                                                                  "(view_index, u, v)")
            i, u, v = (_int_in(x, f"target_pixel[{k}]", 0, UINT32_MAX)
                       for k, x in enumerate(parts))
            if i >= len(views):
                raise InvalidArgumentError.single(
                    "target_pixel[0]", f"view index {i}, but there are {len(views)} view(s)")
            req.target.pixel.CopyFrom(types_pb2.PixelTarget(view_index=i, u=u, v=v))
        if workspace_m is not None:
            corners = _items(workspace_m, 2)
            if corners is None:
                raise InvalidArgumentError.single("workspace_m", "expected (min_xyz_m, "
                                                                 "max_xyz_m)")
            req.workspace.min_m.CopyFrom(_vector3(corners[0], "workspace_m[0]"))
            req.workspace.max_m.CopyFrom(_vector3(corners[1], "workspace_m[1]"))
        _constrain(req.constraints, grasp_types, max_candidates, approach_cone_axis,
                   max_approach_angle_deg)
        return req

    def plan_interface(
        self, hand: str, object_points_m: np.ndarray, cgrs: types_pb2.ContactGraspArray, *,
        object_normals: np.ndarray | None = None, scene_points_m: np.ndarray | None = None,
        table_z_m: float | None = None, grasp_types: Sequence[str] = (),
        max_candidates: int = 0, approach_cone_axis: Sequence[float] | None = None,
        max_approach_angle_deg: float = 0.0, request_id: str | None = None,
    ) -> PlanResult:
        """Mode ``interface``: object cloud + CGRs (world frame) -> ranked hand grasps.

        ``object_points_m``, ``object_normals``, ``scene_points_m``: [N, 3]; ``cgrs`` from
        ``cgr_array``. Malformed arguments raise ``InvalidArgumentError`` naming them."""
        req = grasp_pb2.PlanGraspRequest(hand=_hand_name(hand),
                                         mode=grasp_pb2.GRASP_MODE_INTERFACE)
        req.interface.object.CopyFrom(object_geometry(object_points_m, object_normals))
        if not isinstance(cgrs, types_pb2.ContactGraspArray):
            raise InvalidArgumentError.single(
                "cgrs", f"{type(cgrs).__name__}: build it with cgr_array(...)")
        req.interface.cgrs.CopyFrom(cgrs)
        if scene_points_m is not None:
            req.scene_points_m.CopyFrom(to_ndarray(_points_array(scene_points_m,
                                                                 "scene_points_m")))
        if table_z_m is not None:
            z_m = _float_array(table_z_m, "table_z_m")
            if z_m.shape != ():
                raise InvalidArgumentError.single("table_z_m", f"{table_z_m!r}: expected one "
                                                               "number (metres)")
            req.table_z_m = float(z_m)
        _constrain(req.constraints, grasp_types, max_candidates, approach_cone_axis,
                   max_approach_angle_deg)
        return self.plan_request(req, request_id)


    # --- plan history (the gateway keeps its newest plans) ------------------------------------
    def recent_plans(self, limit: int = 20) -> list[dict[str, Any]]:
        """The gateway's newest kept plans first: request id, time, hand, mode, links."""
        return self._get_json(f"/v1/grasps?limit={_int_in(limit, 'limit', 1, 1000)}")

    def _kept_plan(self, request_id: str, include_request: bool) -> grasp_pb2.GetPlanResponse:
        rid = uuid.uuid4().hex
        try:
            return self._grasp.GetPlan(
                grasp_pb2.GetPlanRequest(request_id=_plan_id(request_id),
                                         include_request=include_request),
                timeout=self.timeout_s, metadata=(("x-request-id", rid),))
        except grpc.RpcError as exc:
            raise self._rpc_error(exc, rid, self.timeout_s) from exc

    def get_plan(self, request_id: str) -> PlanResult:
        """A kept plan, as it was answered (gRPC ``GetPlan``)."""
        kept = self._kept_plan(request_id, include_request=False)
        return PlanResult.from_proto(kept.plan, kept.hand)

    def get_plan_request(self, request_id: str) -> grasp_pb2.PlanGraspRequest:
        """The request of a kept plan as the gateway received it (``plan_request`` replays
        it)."""
        return self._kept_plan(request_id, include_request=True).request

    def save_viewer(self, request_id: str, path: str | Path, top: int = 5) -> Path:
        """Write the gateway's self-contained 3-D page of a kept plan (scene, target, the best
        ``top`` grasps with the hand drawn) to ``path``; open it in any browser, offline."""
        resp = self._request("GET", f"{plan_path(_plan_id(request_id))}/viewer",
                             params={"top": _int_in(top, "top", 1, 64)})
        _raise_for_problem(resp)
        path = Path(path)
        path.write_text(resp.text, encoding="utf-8")
        return path


def _plan_id(request_id: Any) -> str:
    if not isinstance(request_id, str) or not request_id:
        raise InvalidArgumentError.single("request_id", f"{request_id!r}: expected the request "
                                                        "id of a plan (PlanResult.request_id)")
    return request_id


def _constrain(c: types_pb2.GraspConstraints, grasp_types: Sequence[str], max_candidates: int,
               approach_cone_axis: Sequence[float] | None, max_approach_angle_deg: float) -> None:
    if isinstance(grasp_types, str) or not all(isinstance(t, str) and t for t in grasp_types):
        raise InvalidArgumentError.single(
            "grasp_types", f"{grasp_types!r}: expected a list of grasp type names, e.g. "
                           "['Large_Diameter']")
    c.grasp_types.extend(grasp_types)
    c.max_candidates = _int_in(max_candidates, "max_candidates", 0, UINT32_MAX)
    angle = max_approach_angle_deg
    if isinstance(angle, bool) or not isinstance(angle, int | float | np.floating):
        raise InvalidArgumentError.single("max_approach_angle_deg", f"{angle!r} is not a number")
    if approach_cone_axis is None:
        if angle != 0:
            raise InvalidArgumentError.single(
                "max_approach_angle_deg", "needs approach_cone_axis (e.g. (0, 0, -1) for "
                                          "approaches from above)")
        return
    axis = _vector3(approach_cone_axis, "approach_cone_axis")
    if axis.x == axis.y == axis.z == 0:
        raise InvalidArgumentError.single("approach_cone_axis", "must be a non-zero 3-vector")
    if not (math.isfinite(angle) and 0 < angle <= 180):
        raise InvalidArgumentError.single("max_approach_angle_deg",
                                          f"{angle} is outside (0, 180] (degrees)")
    c.approach_cone_axis.CopyFrom(axis)
    c.max_approach_angle_deg = angle


def grpc_channel(target: Any, name: str, whose: str, timeout_s: Any) -> grpc.Channel:
    """A channel to ``target`` (HOST:PORT or any gRPC target form, not http://) taking the
    contract's largest messages, after checking it and ``timeout_s`` (seconds > 0)."""
    if not isinstance(target, str) or not target or target.startswith(("http://", "https://")):
        raise InvalidArgumentError.single(
            name, f"{target!r}: expected HOST:PORT ({whose} gRPC port), without http://")
    if isinstance(timeout_s, bool) or not isinstance(timeout_s, int | float) \
            or not (math.isfinite(timeout_s) and timeout_s > 0):
        raise InvalidArgumentError.single("timeout_s", f"{timeout_s!r}: expected a finite "
                                                       "number of seconds > 0")
    return grpc.insecure_channel(target, options=[
        ("grpc.max_receive_message_length", MAX_MESSAGE_BYTES),
        ("grpc.max_send_message_length", MAX_MESSAGE_BYTES)])


def grpc_health(stub: health_pb2_grpc.HealthStub, service: str, server: str, target: str,
                names: str) -> str:
    """The serving status of ``service`` on ``server`` at ``target``; ``names`` lists the
    service names it answers for, quoted in the error for an unknown one."""
    try:
        resp = stub.Check(health_pb2.HealthCheckRequest(service=service), timeout=2.0)
    except grpc.RpcError as exc:
        if exc.code() == grpc.StatusCode.NOT_FOUND:
            raise AdavlgError("NOT_FOUND", f"gRPC health of {target}: no service {service!r} "
                                           f"(try {names})") from exc
        raise rpc_error(exc, server, target, "", 2.0) from exc
    return health_pb2.HealthCheckResponse.ServingStatus.Name(resp.status)


def object_geometry(points_m: Any, normals: Any | None = None) -> types_pb2.ObjectGeometry:
    """An object cloud for the contract: ``points_m`` [N, 3] and optional ``normals``
    [N, 3], world frame; refused naming ``object_points_m`` / ``object_normals``."""
    points = _points_array(points_m, "object_points_m")
    obj = types_pb2.ObjectGeometry(points_m=to_ndarray(points))
    if normals is not None:
        n = _points_array(normals, "object_normals")
        if len(n) != len(points):
            raise InvalidArgumentError.single("object_normals",
                                              f"{len(n)} normals for {len(points)} points")
        obj.normals.CopyFrom(to_ndarray(n))
    return obj


def rpc_error(exc: grpc.RpcError, service: str, target: str, request_id: str,
              timeout_s: float) -> AdavlgError:
    """A gRPC failure as ``AdavlgError``: the service's status with its field violations, or,
    when the call never reached an adavlg server (no request id in the trailers), a
    ``GatewayUnreachableError`` / deadline naming ``service`` and ``target``."""
    code, details = exc.code(), exc.details() or ""
    trailing = exc.trailing_metadata() if hasattr(exc, "trailing_metadata") else None
    answered = any(k == "x-request-id" for k, _ in (trailing or ()))
    if code == grpc.StatusCode.UNAVAILABLE and not answered:
        return GatewayUnreachableError("UNAVAILABLE", f"{service} gRPC {target} unreachable: "
                                                      f"{details}", request_id)
    if code == grpc.StatusCode.DEADLINE_EXCEEDED and not answered:
        return AdavlgError("DEADLINE_EXCEEDED", f"{service} gRPC {target}: no answer within "
                                                f"{timeout_s:g} s", request_id)
    return AdavlgError(code.name, details, request_id, _violations(exc))


def _violations(exc: grpc.RpcError) -> list[dict[str, str]]:
    return [{"field": v.field, "description": v.description} for v in field_violations(exc)]


_TRACK_STATE = {tracker_pb2.TRACK_STATE_INITIALIZED: "initialized",
                tracker_pb2.TRACK_STATE_TRACKING: "tracking",
                tracker_pb2.TRACK_STATE_LOST: "lost",
                tracker_pb2.TRACK_STATE_REACQUIRED: "reacquired",
                tracker_pb2.TRACK_STATE_UNSPECIFIED: "unspecified"}


@dataclass
class TrackUpdate:
    """One tracker answer: the object's motion since the plan and the grasps moved with it.

    ``state`` "lost" means the grasps are the last trusted ones: do not follow them."""

    seq: int  # of the frame this answers
    state: str  # tracking / lost / reacquired
    T_0_t: np.ndarray  # [4, 4], world frame: x_t = T_0_t x_0
    confidence: float
    T_world_base: np.ndarray  # [G, 4, 4]
    T_world_pregrasp: np.ndarray  # [G, 4, 4]
    dropped_frames: int  # frames superseded before they were processed
    stage_ms: dict[str, float]
    grasps: list[types_pb2.HandGrasp] = field(repr=False)

    @classmethod
    def from_proto(cls, r: tracker_pb2.TrackResponse) -> TrackUpdate:
        gs = list(r.grasps)
        return cls(int(r.seq), _TRACK_STATE.get(r.state, "unspecified"),
                   poses_to_matrices([r.object_motion], "object_motion")[0], r.confidence,
                   poses_to_matrices([g.base_pose for g in gs], "grasps[{}].base_pose"),
                   poses_to_matrices([g.pregrasp_pose if g.HasField("pregrasp_pose")
                                      else g.base_pose for g in gs],
                                     "grasps[{}].pregrasp_pose"),
                   int(r.dropped_frames), dict(r.timings.stage_ms), gs)


_END = object()


class TrackStream:
    """A ``TrackGrasp`` session: `plan` is the first answer; `send` frames, `recv` updates.

    Frames are queued and sent in order; the tracker processes the newest waiting one, so an
    update may answer a later frame than the one sent before it (``TrackUpdate.seq`` says
    which, ``dropped_frames`` how many were skipped)."""

    def __init__(self, stub: grasp_pb2_grpc.GraspServiceStub,
                 start: grasp_pb2.PlanGraspRequest, request_id: str, timeout_s: float,
                 target: str) -> None:
        self.request_id = request_id
        self.timeout_s = timeout_s
        self._target = target
        self._outbox: queue.Queue[Any] = queue.Queue()
        self._inbox: queue.Queue[Any] = queue.Queue()
        self._seq = 0
        self._closed = False
        self._outbox.put(grasp_pb2.TrackGraspRequest(start=start))
        self._call = stub.TrackGrasp(self._requests(), metadata=(("x-request-id", request_id),))
        self._reader = threading.Thread(target=self._read, daemon=True,
                                        name=f"track-{request_id[:8]}")
        self._reader.start()
        try:
            first = self._next(timeout_s)
        except StopIteration:
            first = grasp_pb2.TrackGraspResponse()
        if not first.HasField("plan"):
            self.close()
            raise AdavlgError("INTERNAL", "TrackGrasp answered without a plan", request_id)
        self.plan = PlanResult.from_proto(first.plan, start.hand)

    def _requests(self) -> Iterator[grasp_pb2.TrackGraspRequest]:
        while True:
            item = self._outbox.get()
            if item is _END:
                return
            yield item

    def _read(self) -> None:
        try:
            for response in self._call:
                self._inbox.put(response)
        except grpc.RpcError as exc:
            self._inbox.put(exc)
        self._inbox.put(_END)

    def _next(self, timeout_s: float | None) -> Any:
        try:
            item = self._inbox.get(timeout=timeout_s)
        except queue.Empty:
            raise AdavlgError("DEADLINE_EXCEEDED", f"no tracking update within {timeout_s:g} s",
                              self.request_id) from None
        if isinstance(item, grpc.RpcError):
            self._inbox.put(_END)
            raise rpc_error(item, "gateway", self._target, self.request_id, self.timeout_s)
        if item is _END:
            self._inbox.put(_END)
            raise StopIteration
        return item

    @property
    def tracking(self) -> bool:
        """False when the plan had no grasps to track (the gateway then ends the stream)."""
        return len(self.plan) > 0

    def send(self, views: Sequence[types_pb2.CameraView], stamp_s: float | None = None) -> int:
        """Queue one camera frame (``stamp_s``: capture time, seconds; default now); returns
        its seq, echoed in the update that answers it."""
        if self._closed:
            raise InvalidArgumentError.single("stream", "send after close")
        views = list(views)
        for i, view in enumerate(views):
            if not isinstance(view, types_pb2.CameraView):
                raise InvalidArgumentError.single(
                    f"views[{i}]", f"{type(view).__name__}: build views with camera_view(...)")
        if not views:
            raise InvalidArgumentError.single("views", "at least one view is required")
        self._seq += 1
        frame = tracker_pb2.TrackFrame(seq=self._seq, views=views)
        frame.stamp.FromNanoseconds(int((time.time() if stamp_s is None else stamp_s) * 1e9))
        self._outbox.put(grasp_pb2.TrackGraspRequest(frame=frame))
        return self._seq

    def recv(self, timeout_s: float | None = None) -> TrackUpdate | None:
        """The next update (blocking up to ``timeout_s``, default the client's timeout);
        None when the stream has ended."""
        try:
            item = self._next(self.timeout_s if timeout_s is None else timeout_s)
        except StopIteration:
            return None
        return TrackUpdate.from_proto(item.update)

    def __iter__(self) -> Iterator[TrackUpdate]:
        while (update := self.recv()) is not None:
            yield update

    def close(self) -> list[TrackUpdate]:
        """Stop sending; the updates still owed for frames already sent are returned."""
        if not self._closed:
            self._closed = True
            self._outbox.put(_END)
        rest = []
        while (update := self.recv()) is not None:
            rest.append(update)
        return rest

    def cancel(self) -> None:
        self._closed = True
        self._outbox.put(_END)
        self._call.cancel()

    def __enter__(self) -> TrackStream:
        return self

    def __exit__(self, *exc: object) -> None:
        if exc[0] is None:
            self.close()
        else:
            self.cancel()
