"""Gateway ranking: by the scorer's beta (stable first), or, without a scorer model, by CGR
probability times the hand's type prior."""

from __future__ import annotations

import asyncio
from types import SimpleNamespace

import grpc
import numpy as np

from adavlg.codecs import to_ndarray
from adavlg.v1 import scorer_pb2, types_pb2
from services.gateway.compose import group_by_instance, instance_objects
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
            contact_counts=to_ndarray(np.arange(len(self.beta), dtype=np.int32)),
            model_version="fake.pt@abc")


def _grasps() -> list[types_pb2.HandGrasp]:
    # Mapper order (CGR probability): a, b, c, d.
    return [types_pb2.HandGrasp(hand="dh3", grasp_type=t, score=s)
            for t, s in (("pose1", 0.9), ("pose2", 0.8), ("pose3", 0.7), ("pose4", 0.6))]


def _planner(beta: list[float] | None) -> GraspPlanner:
    planner = GraspPlanner(SimpleNamespace(scorer=_Scorer(beta)))  # type: ignore[arg-type]
    planner.type_priors = {"dh3": {"pose1": 0.1, "pose2": 0.9, "pose3": 0.5, "pose4": 0.5}}
    return planner


def _rank(planner: GraspPlanner) -> tuple[int, list[types_pb2.HandGrasp], str]:
    return asyncio.run(planner._rank("dh3", types_pb2.ObjectGeometry(), _grasps(),
                                     Deadline(5.0)))


def test_scorer_beta_orders_candidates_and_reports_contacts() -> None:
    planner = _planner([0.2, 0.7, 0.95, 0.5])
    planner.scorer_ranking = "scorer"
    ranking, grasps, model = _rank(planner)
    assert ranking == types_pb2.RANKING_SCORER and model == "fake.pt@abc"
    assert [g.grasp_type for g in grasps] == ["pose3", "pose2", "pose4", "pose1"]
    assert [round(g.score, 2) for g in grasps] == [0.95, 0.7, 0.5, 0.2]
    assert [g.contact_count for g in grasps] == [2, 1, 3, 0]


def test_without_a_scorer_model_the_type_prior_ranks() -> None:
    ranking, grasps, model = _rank(_planner(None))
    assert ranking == types_pb2.RANKING_CGR_TYPE_PRIOR and model == ""  # nothing scored
    # 0.9*0.1, 0.8*0.9, 0.7*0.5, 0.6*0.5
    assert [g.grasp_type for g in grasps] == ["pose2", "pose3", "pose4", "pose1"]


def test_scorer_type_prior_keeps_stable_grasps_first_and_weighs_them_by_type() -> None:
    ranking, grasps, _ = _rank(_planner([0.2, 0.7, 0.95, 0.6]))  # the default
    assert ranking == types_pb2.RANKING_SCORER_TYPE_PRIOR
    # stable: pose2 0.7*0.9=0.63, pose3 0.95*0.5=0.475, pose4 0.6*0.5=0.3; then pose1 (0.2)
    assert [g.grasp_type for g in grasps] == ["pose2", "pose3", "pose4", "pose1"]


class _PerObjectScorer:
    """beta = 0.1 x the instance id of the object it was asked about; remembers requests."""

    def __init__(self) -> None:
        self.requests: list[scorer_pb2.ScoreRequest] = []

    async def Score(self, request: scorer_pb2.ScoreRequest, **_: object,
                    ) -> scorer_pb2.ScoreResponse:
        self.requests.append(request)
        n = len(request.candidates)
        return scorer_pb2.ScoreResponse(
            stability=to_ndarray(np.full(n, 0.1 * request.object.instance_id, np.float32)),
            contact_counts=to_ndarray(np.full(n, request.object.instance_id, np.int32)))


def test_every_candidate_is_scored_against_its_own_instance_in_clutter() -> None:
    points = np.array([[0, 0, 0], [0, 0, 0.01], [0.3, 0, 0], [0.3, 0, 0.01], [0, 0.3, 0]],
                      np.float32)
    normals = np.tile(np.array([[0, 0, 1.0]], np.float32), (5, 1))
    ids = np.array([7, 7, 9, 9, 4])
    objects = instance_objects(points, normals, ids, [7, 9])
    scorer = _PerObjectScorer()
    planner = GraspPlanner(SimpleNamespace(scorer=scorer))  # type: ignore[arg-type]
    planner.scorer_ranking = "scorer"
    grasps = [types_pb2.HandGrasp(hand="dh3", grasp_type=f"g{i}",
                                  source=types_pb2.ContactGrasp(instance_id=inst))
              for i, inst in enumerate((9, 7, 9, 0))]
    whole = types_pb2.ObjectGeometry(instance_id=5)  # the interface's union of instances
    _, ranked, _ = asyncio.run(planner._rank("dh3", whole, grasps, Deadline(5.0), objects))
    by_type = {g.grasp_type: (round(g.score, 2), g.contact_count) for g in ranked}
    assert by_type == {"g0": (0.9, 9), "g1": (0.7, 7), "g2": (0.9, 9), "g3": (0.5, 5)}
    seen = {r.object.instance_id: len(r.candidates) for r in scorer.requests}
    assert seen == {9: 2, 7: 1, 5: 1}
    # each instance's request carries only that instance's points
    nine = next(r for r in scorer.requests if r.object.instance_id == 9)
    assert list(nine.object.points_m.shape) == [2, 3]


def test_candidates_on_unknown_instances_fall_back_to_the_interface_object() -> None:
    groups = group_by_instance(np.array([3, 0, 5, 3, 8]), {3, 5})
    assert {k: v.tolist() for k, v in groups.items()} == {0: [1, 4], 3: [0, 3], 5: [2]}


class _PeakScorer:
    """beta 0.99 exactly at x = 0 and 0.2 a few mm off it; 0.9 anywhere near x = 0.1 m."""

    def __init__(self) -> None:
        self.sizes: list[int] = []

    async def Score(self, request: scorer_pb2.ScoreRequest, **_: object,
                    ) -> scorer_pb2.ScoreResponse:
        self.sizes.append(len(request.candidates))
        p = np.array([[c.base_pose.position_m.x, c.base_pose.position_m.y,
                       c.base_pose.position_m.z] for c in request.candidates])
        peak = np.linalg.norm(p, axis=1) < 1e-4
        beta = np.where(p[:, 0] > 0.05, 0.9, np.where(peak, 0.99, 0.2)).astype(np.float32)
        return scorer_pb2.ScoreResponse(
            stability=to_ndarray(beta),
            contact_counts=to_ndarray(np.full(len(beta), 5, np.int32)))


def test_robust_reranking_prefers_a_grasp_whose_neighbourhood_also_holds() -> None:
    grasps = [types_pb2.HandGrasp(hand="dh3", grasp_type="pose1"),
              types_pb2.HandGrasp(hand="dh3", grasp_type="pose2"),
              types_pb2.HandGrasp(hand="dh3", grasp_type="pose3")]
    grasps[1].base_pose.position_m.x = 0.1
    grasps[2].base_pose.position_m.x = -0.3  # 0.2 everywhere: ranks last, outside the top 2
    scorer = _PeakScorer()
    planner = GraspPlanner(SimpleNamespace(scorer=scorer))  # type: ignore[arg-type]
    planner.scorer_ranking = "scorer"
    _, point, _ = asyncio.run(planner._rank("dh3", types_pb2.ObjectGeometry(),
                                         [types_pb2.HandGrasp.FromString(
                                             g.SerializeToString()) for g in grasps],
                                         Deadline(5.0)))
    assert [g.grasp_type for g in point] == ["pose1", "pose2", "pose3"]
    planner.robust_top, planner.robust_step_m = 2, 0.003
    _, robust, _ = asyncio.run(planner._rank("dh3", types_pb2.ObjectGeometry(), grasps,
                                          Deadline(5.0)))
    assert [g.grasp_type for g in robust] == ["pose2", "pose1", "pose3"]
    assert [round(g.score, 3) for g in robust] == [0.9, round((0.99 + 6 * 0.2) / 7, 3), 0.2]
    assert scorer.sizes[-1] == 2 * 6  # the shifted copies of the top 2 only
    # the shifted copies never reach the client: the poses it gets are the planned ones
    assert robust[1].base_pose.position_m.x == 0.0 and robust[0].base_pose.position_m.x == 0.1
