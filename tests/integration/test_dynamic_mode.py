"""Mode dynamic end to end: TrackGrasp plans on a rendered validation scene, then the grasps on
the planned object follow it as the simulator moves it (ground truth only scores the answer).
"""

from __future__ import annotations

from collections.abc import Iterator

import grpc
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from adavlg.client import GraspClient
from adavlg.rich_status import field_violations
from adavlg.v1 import grasp_pb2, grasp_pb2_grpc, tracker_pb2
from sim_harness.cameras import render
from sim_harness.loop import target_body, views_from_frames
from sim_harness.scenes import SceneGenerator, load_scene_world
from sim_harness.world import World
from tests.conftest import Stack


@pytest.fixture(scope="module")
def scene() -> Iterator[tuple[World, list]]:
    spec = SceneGenerator("validation").generate("loose", 1)  # a pan and a second object
    world = load_scene_world(spec)
    yield world, list(spec.cameras)
    world.close()


def _views(world: World, cameras: list) -> list:
    return views_from_frames([render(world.client_id, c) for c in cameras])


def test_the_planned_grasps_follow_the_moving_object(stack: Stack, scene) -> None:
    world, cameras = scene
    with GraspClient(stack.http_url, stack.grpc_target("gateway"), timeout_s=120) as client, \
            client.track(_views(world, cameras), "parallel", max_candidates=8) as stream:
        plan = stream.plan
        assert stream.tracking and len(plan) > 0, plan.empty_reason
        instance = plan.target_instance_id or plan.grasps[0].source.instance_id
        on_target = np.array([g.source.instance_id == instance for g in plan.grasps])
        G0 = plan.T_world_base[on_target]
        c = plan.grasps[0].source.contact_point_m
        body = target_body(world, np.array([c.x, c.y, c.z]))
        T0 = world.T_world_object(body)
        R0 = Rotation.from_matrix(T0[:3, :3])
        for k in (1, 2):  # ~1 cm and 4 deg of yaw per frame
            world.set_pose(body, T0[:3, 3] + np.array([0.01 * k, 0.004 * k, 0.0]),
                           (Rotation.from_euler("z", 4.0 * k, degrees=True) * R0).as_quat())
            T_true = world.T_world_object(body) @ np.linalg.inv(T0)
            seq = stream.send(_views(world, cameras))
            update = stream.recv()
            assert update is not None, "the stream ended without an update"
            assert update.seq == seq  # one frame in flight: the update answers it
            assert update.state == "tracking", (k, update.confidence)
            assert update.T_world_base.shape == G0.shape
            expected = np.einsum("ij,gjk->gik", T_true, G0)
            err = np.linalg.norm(update.T_world_base[:, :3, 3] - expected[:, :3, 3], axis=1)
            assert err.max() < 0.02, (k, err)
            moved = np.linalg.norm(expected[:, :3, 3] - G0[:, :3, 3], axis=1)
            assert (moved > 0.005 * k).all()  # the check is not satisfied by standing still
        assert stream.close() == []


def test_a_track_grasp_stream_must_start_with_a_plan(stack: Stack, scene) -> None:
    world, cameras = scene
    frame = tracker_pb2.TrackFrame(seq=1, views=_views(world, cameras))
    with grpc.insecure_channel(stack.grpc_target("gateway"),
                               options=[("grpc.max_send_message_length", 64 << 20)]) as channel:
        stub = grasp_pb2_grpc.GraspServiceStub(channel)
        with pytest.raises(grpc.RpcError) as err:
            list(stub.TrackGrasp(iter([grasp_pb2.TrackGraspRequest(frame=frame)]), timeout=60))
    assert err.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert [v.field for v in field_violations(err.value)] == ["start"]
