"""Rendered depth + published calibration must land points on the true surfaces."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim_harness.cameras import (
    Camera,
    DepthNoise,
    Intrinsics,
    RigSpec,
    apply_depth_noise,
    backproject,
    look_at,
    make_rig,
)
from sim_harness.geometry import point_mesh_distance
from sim_harness.objects import ObjectSpec
from sim_harness.world import World

TOLERANCE_M = 0.002


@pytest.fixture(scope="module")
def world() -> World:
    w = World(seed=3)
    # A procedural object with parts, a thin-bladed one, a hollow one and a random_urdf.
    w.add_object(ObjectSpec("mug", 11, "train"), [0.05, 0.04, 0.06], [0.0, 0.0, 0.38, 0.92])
    w.add_object(ObjectSpec("knife", 12, "train"), [-0.08, 0.06, 0.02], [0.7, 0.0, 0.0, 0.7])
    w.add_object(ObjectSpec("bowl", 13, "train"), [-0.06, -0.08, 0.03])
    w.add_object(ObjectSpec("random_urdf", 42, "train"), [0.09, -0.07, 0.05])
    w.settle(240)
    yield w
    w.close()


def test_default_rig_is_four_around_at_45_degrees_plus_top_down() -> None:
    cameras = make_rig()
    assert [c.name for c in cameras] == ["around_0", "around_1", "around_2", "around_3", "top"]
    target = np.array(RigSpec().target_m)
    for camera in cameras:
        k = camera.intrinsics
        assert (k.width, k.height) == (320, 240)
        T = camera.T_world_camera
        np.testing.assert_allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-12)
        assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
        forward = target - T[:3, 3]
        np.testing.assert_allclose(T[:3, 2], forward / np.linalg.norm(forward), atol=1e-12)
    for camera in cameras[:4]:
        forward = camera.T_world_camera[:3, 2]
        assert np.rad2deg(np.arcsin(-forward[2])) == pytest.approx(45.0)
        assert camera.T_world_camera[2, 1] < 0  # image y (down) points down in the world
    np.testing.assert_allclose(cameras[4].T_world_camera[:3, 2], [0, 0, -1], atol=1e-12)


@pytest.mark.parametrize("camera_index", [0, 2, 4])
def test_backprojected_depth_lies_on_each_object_surface(world: World, camera_index: int) -> None:
    camera = make_rig()[camera_index]
    frame = world.render(camera)
    for body in world.object_ids:
        mask = frame.body_id == body
        assert mask.sum() > 50, f"{world.objects[body].spec.name} barely visible"
        points = backproject(frame.depth_m, camera.intrinsics, camera.T_world_camera, mask)
        mesh, _ = world.object_mesh_world(body)
        distance = point_mesh_distance(points, mesh)
        # No mask erosion: depth and segmentation come from the same raster sample per pixel,
        # so silhouette pixels are not mixed.
        summary = (world.objects[body].spec.name, np.percentile(distance, [50, 99, 100]))
        assert np.mean(distance < TOLERANCE_M) >= 0.99, summary
        # Exact calibration puts the median on the surface; half a pixel off would be ~1 mm.
        assert np.median(distance) < 1e-4, summary
    table = backproject(
        frame.depth_m, camera.intrinsics, camera.T_world_camera, frame.body_id == world.table_id
    )
    assert np.abs(table[:, 2] - world.table.top_z_m).max() < 1e-3


def test_off_centre_principal_point_and_resolution_are_honoured(world: World) -> None:
    # A camera looking obliquely at the table: any error in cx/cy tilts the back-projected
    # table out of the plane z = 0.
    base = Intrinsics.from_fov(161, 97, 50.0)
    intrinsics = dataclasses.replace(base, cx=base.cx + 17.0, cy=base.cy - 9.0, fx=base.fx * 1.1)
    camera = Camera(
        "oblique",
        intrinsics,
        look_at(np.array([0.45, 0.2, 0.35]), np.zeros(3), np.array([0.3, 1.0, 0.2])),
    )
    frame = world.render(camera)
    assert frame.depth_m.shape == (97, 161)
    table = backproject(
        frame.depth_m, intrinsics, camera.T_world_camera, frame.body_id == world.table_id
    )
    assert len(table) > 1000
    assert np.abs(table[:, 2]).max() < 1e-3


def test_rgb_depth_and_segmentation_are_consistent(world: World) -> None:
    frame = world.render(make_rig()[4])
    assert frame.rgb.shape == (240, 320, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth_m.dtype == np.float32
    hit = frame.body_id >= 0
    assert np.all(frame.depth_m[hit] > 0)
    assert np.all(frame.depth_m[~hit] == 0)


def test_depth_noise_is_seeded_and_drops_out() -> None:
    depth = np.full((120, 160), 0.8, dtype=np.float32)
    depth[:10] = 0.0
    noise = DepthNoise(relative_sigma=0.01, dropout_probability=0.05)
    a = apply_depth_noise(depth, noise, np.random.default_rng(1))
    b = apply_depth_noise(depth, noise, np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)
    assert np.all(a[:10] == 0)
    dropped = np.mean(a[10:] == 0)
    assert 0.03 < dropped < 0.07
    valid = a[10:][a[10:] > 0]
    assert np.std(valid / 0.8 - 1) == pytest.approx(0.01, rel=0.1)


def test_picture_cameras_keep_the_pose_and_view_and_the_closeup_looks_at_the_contact() -> None:
    import numpy as np

    from sim_harness.cameras import Camera, Intrinsics, closeup_camera, look_at, picture_camera

    cam = Camera("cam0", Intrinsics.from_fov(320, 240, 60.0),
                 look_at(np.array([0.5, 0.5, 0.6]), np.zeros(3)))
    big = picture_camera(cam, 1.5)
    assert (big.intrinsics.width, big.intrinsics.height) == (480, 360)
    assert big.intrinsics == Intrinsics.from_fov(480, 360, 60.0)  # same field of view
    np.testing.assert_array_equal(big.T_world_camera, cam.T_world_camera)
    contact = np.array([0.1, -0.05, 0.03])
    near = closeup_camera(contact, cam.T_world_camera[:3, 3], distance_m=0.35)
    eye, axis = near.T_world_camera[:3, 3], near.T_world_camera[:3, 2]
    assert abs(np.linalg.norm(eye - contact) - 0.35) < 1e-12
    np.testing.assert_allclose(eye + axis * 0.35, contact, atol=1e-12)  # optical axis hits it
    assert eye[2] > contact[2]  # from above, on the overview camera's side
    assert np.dot(eye[:2] - contact[:2], cam.T_world_camera[:2, 3] - contact[:2]) > 0
