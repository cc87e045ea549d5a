"""Gateway ranking: by the scorer's beta (stable first), or, without a scorer model, by CGR
probability times the hand's type prior."""

from __future__ import annotations

import asyncio
from types import SimpleNamespace

import grpc
import numpy as np

from adavlg.codecs import to_ndarray
from adavlg.v1 import scorer_pb2, types_pb2
from services.gateway.orchestrator import Deadline, GraspPlanner


class _Unimplemented(grpc.aio.AioRpcError):
    def __init__(self) -> None:
        super().__init__(grpc.StatusCode.UNIMPLEMENTED, grpc.aio.Metadata(),
                         grpc.aio.Metadata(), "no model")


class _Scorer:
    def __init__(self, beta: list[float] | None) -> None:
        self.beta = beta

    async def Score(self, request: scorer_pb2.ScoreRequest, **_: object,
                    ) -> scorer_pb2.ScoreResponse:
        if self.beta is None:
            raise _Unimplemented()
        return scorer_pb2.ScoreResponse(
            stability=to_ndarray(np.array(self.beta, np.float32)),
            contact_counts=to_ndarray(np.arange(len(self.beta), dtype=np.int32)))


def _grasps() -> list[types_pb2.HandGrasp]:
    # Mapper order (CGR probability): a, b, c, d.
    return [types_pb2.HandGrasp(hand="dh3", grasp_type=t, score=s)
            for t, s in (("pose1", 0.9), ("pose2", 0.8), ("pose3", 0.7), ("pose4", 0.6))]


def _planner(beta: list[float] | None) -> GraspPlanner:
    planner = GraspPlanner(SimpleNamespace(scorer=_Scorer(beta)))  # type: ignore[arg-type]
    planner.type_priors = {"dh3": {"pose1": 0.1, "pose2": 0.9, "pose3": 0.5, "pose4": 0.5}}
    return planner


def _rank(planner: GraspPlanner) -> tuple[int, list[types_pb2.HandGrasp]]:
    return asyncio.run(planner._rank("dh3", types_pb2.ObjectGeometry(), _grasps(),
                                     Deadline(5.0)))


def test_scorer_beta_orders_candidates_and_reports_contacts() -> None:
    planner = _planner([0.2, 0.7, 0.95, 0.5])
    planner.scorer_ranking = "scorer"
    ranking, grasps = _rank(planner)
    assert ranking == types_pb2.RANKING_SCORER
    assert [g.grasp_type for g in grasps] == ["pose3", "pose2", "pose4", "pose1"]
    assert [round(g.score, 2) for g in grasps] == [0.95, 0.7, 0.5, 0.2]
    assert [g.contact_count for g in grasps] == [2, 1, 3, 0]


def test_without_a_scorer_model_the_type_prior_ranks() -> None:
    ranking, grasps = _rank(_planner(None))
    assert ranking == types_pb2.RANKING_CGR_TYPE_PRIOR
    # 0.9*0.1, 0.8*0.9, 0.7*0.5, 0.6*0.5
    assert [g.grasp_type for g in grasps] == ["pose2", "pose3", "pose4", "pose1"]


def test_scorer_type_prior_keeps_stable_grasps_first_and_weighs_them_by_type() -> None:
    ranking, grasps = _rank(_planner([0.2, 0.7, 0.95, 0.6]))  # the default
    assert ranking == types_pb2.RANKING_SCORER_TYPE_PRIOR
    # stable: pose2 0.7*0.9=0.63, pose3 0.95*0.5=0.475, pose4 0.6*0.5=0.3; then pose1 (0.2)
    assert [g.grasp_type for g in grasps] == ["pose2", "pose3", "pose4", "pose1"]
