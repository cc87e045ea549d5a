"""Mode dynamic's gateway side: what a TrackGrasp stream must start with, and the tracker's
init built from a plan (the tracked object's points, its grasps, the plan's views as W_0)."""

from __future__ import annotations

import numpy as np
import pytest

from adavlg.client import camera_view
from adavlg.codecs import InvalidArgumentError, from_ndarray, matrix_to_pose
from adavlg.v1 import grasp_pb2, tracker_pb2, types_pb2
from services.gateway.history import SceneSnapshot
from services.gateway.tracking import check_start, track_init, tracked_instance


def _views() -> list[types_pb2.CameraView]:
    K = np.array([[100.0, 0.0, 32.0], [0.0, 100.0, 24.0], [0.0, 0.0, 1.0]])
    return [camera_view(np.full((48, 64), 0.5 + 0.1 * i, np.float32), K, np.eye(4),
                        camera_id=f"cam{i}") for i in range(2)]


def _start(mode: int = grasp_pb2.GRASP_MODE_CLUTTERED) -> grasp_pb2.PlanGraspRequest:
    return grasp_pb2.PlanGraspRequest(hand="parallel", mode=mode, views=_views())


def _grasp(instance: int, x: float) -> types_pb2.HandGrasp:
    T = np.eye(4)
    T[:3, 3] = [x, 0.0, 0.1]
    g = types_pb2.HandGrasp(hand="parallel", grasp_type="Pinch", base_pose=matrix_to_pose(T),
                            score=1.0 - x)
    g.source.instance_id = instance
    return g


def _scene() -> SceneSnapshot:
    """Table (0), instance 1 (40 points at x ~ 0.1) and instance 2 (30 points at x ~ -0.1)."""
    rng = np.random.default_rng(0)
    table = rng.uniform(-0.3, 0.3, (100, 3)) * [1, 1, 0]
    one = rng.normal([0.1, 0.0, 0.05], 0.01, (40, 3))
    two = rng.normal([-0.1, 0.0, 0.05], 0.01, (30, 3))
    points = np.concatenate([table, one, two]).astype(np.float32)
    ids = np.concatenate([np.zeros(100), np.ones(40), np.full(30, 2)]).astype(np.int32)
    return SceneSnapshot(points, None, ids, (1, 2))


def _plan(grasps: list[types_pb2.HandGrasp], target: int | None = None,
          ) -> grasp_pb2.PlanGraspResponse:
    plan = grasp_pb2.PlanGraspResponse(request_id="r1", scene_id="scene-1", grasps=grasps,
                                       mode=grasp_pb2.GRASP_MODE_CLUTTERED)
    if target is not None:
        plan.target.instance_id = target
        plan.target.object = "mug"
    return plan


def _field(fn, *args) -> list[str]:
    with pytest.raises(InvalidArgumentError) as err:
        fn(*args)
    return [v.field for v in err.value.violations]


def test_check_start_refuses_anything_but_a_views_plan() -> None:
    frame = grasp_pb2.TrackGraspRequest(frame=tracker_pb2.TrackFrame(seq=1, views=_views()))
    assert _field(check_start, frame) == ["start"]
    assert _field(check_start, None) == ["start"]  # an empty stream
    assert _field(check_start, grasp_pb2.TrackGraspRequest()) == ["start"]
    interface = grasp_pb2.TrackGraspRequest(start=_start(grasp_pb2.GRASP_MODE_INTERFACE))
    assert _field(check_start, interface) == ["start.mode"]
    unspecified = grasp_pb2.TrackGraspRequest(start=_start(grasp_pb2.GRASP_MODE_UNSPECIFIED))
    assert _field(check_start, unspecified) == ["start.mode"]
    for mode in (grasp_pb2.GRASP_MODE_CLUTTERED, grasp_pb2.GRASP_MODE_FUNCTIONAL):
        start = _start(mode)
        assert check_start(grasp_pb2.TrackGraspRequest(start=start)) == start


def test_tracked_instance_prefers_the_grounded_target() -> None:
    grasps = [_grasp(1, 0.1), _grasp(2, -0.1)]
    assert tracked_instance(_plan(grasps, target=2)) == 2
    assert tracked_instance(_plan(grasps)) == 1  # no target: the best grasp's object
    assert tracked_instance(_plan(grasps, target=0)) == 1  # target unset (0) is no target
    assert tracked_instance(_plan([], target=2)) == 2
    assert tracked_instance(_plan([])) == 0


def test_track_init_takes_the_target_instance_and_only_its_grasps() -> None:
    scene = _scene()
    grasps = [_grasp(1, 0.10), _grasp(2, -0.10), _grasp(1, 0.12), _grasp(2, -0.08)]
    start = _start()
    init = track_init(start, _plan(grasps, target=2), scene)
    assert init is not None
    assert (init.scene_id, init.instance_id, init.target.instance_id) == ("scene-1", 2, 2)
    assert init.target.label == "mug"
    points = from_ndarray(init.target.points_m, "points_m", dtypes=("float32",),
                          shape=(None, 3))
    np.testing.assert_array_equal(points, scene.points_m[scene.instance_ids == 2])
    assert not init.target.HasField("descriptors")  # the tracker samples r_0 from the views
    # Instance 2's grasps only, best first as planned.
    assert list(init.grasps) == [grasps[1], grasps[3]]
    assert list(init.reference_views) == list(start.views)
    # Without a grounded target: the best grasp's object (instance 1), no label.
    init = track_init(start, _plan(grasps), scene)
    assert init is not None and init.instance_id == 1 and init.target.label == ""
    assert list(init.grasps) == [grasps[0], grasps[2]]
    assert from_ndarray(init.target.points_m, "p").shape == (40, 3)


def test_track_init_is_none_when_there_is_nothing_to_track() -> None:
    scene = _scene()
    start = _start()
    assert track_init(start, _plan([]), scene) is None  # no grasps at all
    assert track_init(start, _plan([], target=2), scene) is None
    # A target none of the grasps is on: nothing to move with it.
    assert track_init(start, _plan([_grasp(1, 0.1)], target=2), scene) is None
    # A target with too few points in the scene.
    few = SceneSnapshot(scene.points_m[:105], None, scene.instance_ids[:105], (1,))
    assert track_init(start, _plan([_grasp(1, 0.1)], target=1), few) is None


def test_the_plan_workspace_is_the_tracker_workspace() -> None:
    start = _start()
    start.workspace.min_m.CopyFrom(types_pb2.Vec3(x=0.7, y=-0.3, z=-0.02))
    start.workspace.max_m.CopyFrom(types_pb2.Vec3(x=1.3, y=0.3, z=0.4))
    init = track_init(start, _plan([_grasp(1, 0.1)]), _scene())
    assert init is not None and init.workspace == start.workspace
    assert not track_init(_start(), _plan([_grasp(1, 0.1)]), _scene()).HasField("workspace")
