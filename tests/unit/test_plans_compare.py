"""`adavlg plans ID --replay` says what changed between a kept plan and its replay."""

from __future__ import annotations

import math

from adavlg.client import PlanResult
from adavlg.v1 import grasp_pb2
from services.commands import compare_plans


def _plan(rid: str, model: str, grasps: list[tuple[str, float, float, float]]) -> PlanResult:
    """grasps: (type, score, x_m, yaw_rad) of the base pose."""
    r = grasp_pb2.PlanGraspResponse(request_id=rid, scorer_model_version=model,
                                    empty_reason="" if grasps else "no CGR fits the hand")
    for t, score, x, yaw in grasps:
        g = r.grasps.add(hand="dh3", grasp_type=t, score=score)
        g.base_pose.position_m.x = x
        g.base_pose.orientation.z, g.base_pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        g.pregrasp_pose.orientation.w = 1.0
    return PlanResult.from_proto(r, "dh3")


def test_a_replay_that_changed_the_best_grasp_says_how_far_it_moved() -> None:
    then = _plan("a", "m.pt@old", [("pose1", 0.9, 0.0, 0.0), ("pose2", 0.6, 0.0, 0.0)])
    now = _plan("b", "m.pt@new", [("pose2", 0.95, 0.01, math.radians(30))])
    text = "\n".join(compare_plans(then, now, top=3))
    assert "m.pt@old -> m.pt@new" in text
    assert "pose1 0.90" in text and "pose2 0.95" in text
    assert "changed (moved 10.0 mm, turned 30.0 deg)" in text
    assert len([line for line in text.splitlines() if line.strip().startswith(("1 ", "2 "))]) == 2


def test_an_identical_replay_is_unchanged_and_an_empty_one_says_why() -> None:
    then = _plan("a", "m", [("pose1", 0.9, 0.02, 0.1)])
    assert "best grasp: unchanged (moved 0.0 mm, turned 0.0 deg)" in compare_plans(
        then, _plan("b", "m", [("pose1", 0.9, 0.02, 0.1)]))[-1]
    assert compare_plans(then, _plan("b", "m", []))[-1] == (
        "  grasps: 1 then, 0 now (no CGR fits the hand)")
