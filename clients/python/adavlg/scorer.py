"""``ScorerClient``: the hand-agnostic stability scorer on its own (``ScorerService.Score``).

For grasps a robot's own planner proposes: the hand (any hand the stack knows, built-in or
added with ``adavlg hands add``), the object's cloud in the world frame (+z up) and hand grasps
by base pose and joints; the answer is beta, the chance each grasp holds under the lift and
shake protocol, with its hand-object contact count. The gateway ranks its own candidates with
the same call.

    from adavlg.scorer import ScorerClient, hand_grasp

    with ScorerClient("127.0.0.1:50054") as scorer:
        grasps = [hand_grasp("allegro", "Large_Diameter", T, names, q, width_m=0.07)
                  for T, q in my_grasps]
        result = scorer.score("allegro", object_points_m, grasps)
        best = result.stability.argmax()
"""

from __future__ import annotations

import math
import uuid
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import grpc
import numpy as np
from grpc_health.v1 import health_pb2_grpc

from adavlg.client import (
    _float_array,
    _hand_name,
    _rigid_pose,
    grpc_channel,
    grpc_health,
    object_geometry,
    rpc_error,
)
from adavlg.codecs import InvalidArgumentError, from_ndarray, matrix_to_pose
from adavlg.v1 import scorer_pb2, scorer_pb2_grpc, types_pb2


@dataclass
class ScoreResult:
    """Per candidate, in request order: beta and the contact pairs behind it."""

    request_id: str
    stability: np.ndarray  # float32 [K], beta in [0, 1]
    contact_counts: np.ndarray  # int32 [K], hand-object contact pairs under delta_d
    model_version: str  # the scorer weights that answered
    stage_ms: dict[str, float] = field(default_factory=dict)
    total_ms: float = 0.0

    def __len__(self) -> int:
        return len(self.stability)


def hand_grasp(hand: str, grasp_type: str, T_world_base: Any, joint_names: Sequence[str],
               joint_positions: Any, width_m: float,
               preshape_joint_positions: Any | None = None) -> types_pb2.HandGrasp:
    """One candidate for ``ScorerClient.score``: ``T_world_base`` 4x4 rigid pose of the hand
    base (world frame, metres), ``joint_positions`` [n] closed-grasp joints in the order of
    ``joint_names`` (rad or m), ``width_m`` the grasp width the joints were set for (the HOI
    is read in that grasp type's palm contact frame at that width), and the open preshape
    the hand approaches from, which models with closing channels need."""
    names = list(joint_names)
    if not names or not all(isinstance(n, str) and n for n in names):
        raise InvalidArgumentError.single("joint_names", f"{joint_names!r}: expected the "
                                                         "hand's joint names")
    q = _float_array(joint_positions, "joint_positions")
    if q.shape != (len(names),):
        raise InvalidArgumentError.single("joint_positions", f"shape {list(q.shape)}, expected "
                                                             f"[{len(names)}] (joint_names)")
    if isinstance(width_m, bool) or not isinstance(width_m, int | float | np.floating) \
            or not (math.isfinite(width_m) and width_m >= 0):
        raise InvalidArgumentError.single("width_m", f"{width_m!r}: expected metres >= 0")
    if not isinstance(grasp_type, str) or not grasp_type:
        raise InvalidArgumentError.single("grasp_type", f"{grasp_type!r}: expected a grasp "
                                                        "type name such as 'Large_Diameter'")
    g = types_pb2.HandGrasp(hand=_hand_name(hand), grasp_type=grasp_type, joint_names=names,
                            joint_positions=q.tolist(), width_m=float(width_m),
                            base_pose=matrix_to_pose(_rigid_pose(T_world_base,
                                                                 "T_world_base")))
    if preshape_joint_positions is not None:
        pre = _float_array(preshape_joint_positions, "preshape_joint_positions")
        if pre.shape != q.shape:
            raise InvalidArgumentError.single(
                "preshape_joint_positions", f"shape {list(pre.shape)}, expected "
                                            f"[{len(names)}] (joint_names)")
        g.preshape_joint_positions.extend(pre.tolist())
    return g


class ScorerClient:
    """gRPC client of ``ScorerService`` (default port 50054; ``ADAVLG_SCORER_ADDR``)."""

    def __init__(self, target: str = "127.0.0.1:50054", timeout_s: float = 30.0) -> None:
        self._channel = grpc_channel(target, "target", "the scorer's", timeout_s)
        self.target, self.timeout_s = target, timeout_s
        self._scorer = scorer_pb2_grpc.ScorerServiceStub(self._channel)
        self._health = health_pb2_grpc.HealthStub(self._channel)

    def health(self, service: str = "adavlg.v1.ScorerService") -> str:
        """gRPC health of the scorer ('SERVING' once its model is loaded)."""
        return grpc_health(self._health, service, "scorer", self.target,
                           "'' or 'adavlg.v1.ScorerService'")

    def close(self) -> None:
        self._channel.close()

    def __enter__(self) -> ScorerClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def score(self, hand: str, object_points_m: Any,
              candidates: Sequence[types_pb2.HandGrasp], object_normals: Any | None = None,
              request_id: str | None = None) -> ScoreResult:
        """beta per candidate (request order) for ``hand`` grasping the object whose cloud is
        ``object_points_m`` [N, 3] (world frame, metres, +z up: beta depends on where gravity
        pulls); ``object_normals`` [N, 3] outward, or estimated by the scorer. Local mistakes
        raise ``InvalidArgumentError``; the scorer's refusals ``AdavlgError`` naming the field
        (``candidates[k].joint_names``, ...)."""
        req = scorer_pb2.ScoreRequest(hand=_hand_name(hand),
                                      object=object_geometry(object_points_m, object_normals))
        grasps = list(candidates)
        for k, g in enumerate(grasps):
            if not isinstance(g, types_pb2.HandGrasp):
                raise InvalidArgumentError.single(
                    f"candidates[{k}]", f"{type(g).__name__}: build candidates with hand_grasp()")
        req.candidates.extend(grasps)
        rid = request_id or uuid.uuid4().hex
        try:
            resp = self._scorer.Score(req, timeout=self.timeout_s,
                                      metadata=(("x-request-id", rid),))
        except grpc.RpcError as exc:
            raise rpc_error(exc, "scorer", self.target, rid, self.timeout_s) from exc
        beta = from_ndarray(resp.stability, "stability", dtypes=("float32",))
        counts = from_ndarray(resp.contact_counts, "contact_counts", dtypes=("int32",))
        return ScoreResult(
            request_id=resp.request_id or rid, stability=beta.copy(), contact_counts=counts.copy(),
            model_version=resp.model_version, stage_ms=dict(resp.timings.stage_ms),
            total_ms=resp.timings.total_ms)
