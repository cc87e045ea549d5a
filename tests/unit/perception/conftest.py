"""Rendered harness scenes for perception tests (validation split; never held out)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from scipy.spatial import cKDTree

from services.perception.features import EfficientNetLite0Backbone
from services.perception.views import RgbdView
from sim_harness.cameras import Frame, render
from sim_harness.scenes import generate_scene, load_scene_world


@dataclass
class Rendered:
    frames: list[Frame]
    views: list[RgbdView]
    gt_points: np.ndarray  # dense samples of every object's true surface [M, 3]
    gt_normals: np.ndarray  # [M, 3]
    gt_body: np.ndarray  # [M] body id per sample
    tree: cKDTree
    table_z_m: float


def render_scene(level: str, seed: int) -> Rendered:
    scene = generate_scene("validation", level, seed)
    world = load_scene_world(scene)
    try:
        frames = [render(world.client_id, c) for c in scene.cameras]
        pts, nrm, body = [], [], []
        for b in world.object_ids:
            mesh, _ = world.object_mesh_world(b)
            s, faces = mesh.sample(40000, return_index=True, seed=0)
            pts.append(s)
            nrm.append(mesh.face_normals[faces])
            body.append(np.full(len(s), b))
        table_z = world.table.top_z_m
    finally:
        world.close()
    views = [RgbdView(f.rgb, np.where(f.depth_m > 0, f.depth_m, np.nan).astype(np.float32),
                      f.camera.intrinsics.K, f.camera.T_world_camera) for f in frames]
    gt = np.concatenate(pts)
    return Rendered(frames, views, gt, np.concatenate(nrm), np.concatenate(body), cKDTree(gt),
                    table_z)


@pytest.fixture(scope="session")
def random_scene() -> Rendered:
    return render_scene("random", 10_007)


@pytest.fixture(scope="session")
def backbone() -> EfficientNetLite0Backbone:
    return EfficientNetLite0Backbone()
