"""Spatial prior M_s: multi-view RGB-D -> scene cloud, descriptors, instances, scene CGRs."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from services.perception.cgr import (
    CgrOptions,
    SceneCgrs,
    merge_cgrs,
    sample_antipodal_cgrs,
    sample_footprint_cgrs,
)
from services.perception.features import Backbone, ViewStack, feature_field, view_features
from services.perception.fusion import DEFAULT_WORKSPACE_M, FusedCloud, fuse_views
from services.perception.instances import (
    DEFAULT_SEGMENTATION,
    lift_masks,
    segment_instances,
)
from services.perception.views import RgbdView


@dataclass
class PerceptionOptions:
    voxel_size_m: float = 0.003
    workspace: tuple[np.ndarray, np.ndarray] = DEFAULT_WORKSPACE_M
    compute_descriptors: bool = True
    cgr: CgrOptions = field(default_factory=CgrOptions)
    # instances.SEGMENTATIONS: "euclidean" (8 mm connected components), "crease" (also cuts
    # concave creases between touching objects) or "crease_colour" (also colour steps between
    # surfaces: a knife lying in a pan); docs/results/segmentation.md
    segmentation: str = DEFAULT_SEGMENTATION


@dataclass
class InstanceSummary:
    instance_id: int
    point_count: int
    centroid_m: np.ndarray
    extent_m: np.ndarray


@dataclass
class Scene:
    cloud: FusedCloud
    instance_ids: np.ndarray  # int32 [N], 0 = table/background
    instances: list[InstanceSummary]
    descriptors: np.ndarray  # float32 [N, D] (empty [N, 0] when skipped)
    cgrs: SceneCgrs
    table_normal: np.ndarray  # [3]
    table_z_m: float  # height of the table plane under the workspace centre
    stage_ms: dict[str, float]
    views: ViewStack | None = None  # kept for grounding and tracking
    empty_reason: str = ""


def summarise(points: np.ndarray, ids: np.ndarray) -> list[InstanceSummary]:
    out = []
    for i in np.unique(ids[ids > 0]).tolist():
        pts = points[ids == i]
        out.append(InstanceSummary(i, len(pts), pts.mean(axis=0),
                                   pts.max(axis=0) - pts.min(axis=0)))
    return out


class PerceptionCancelledError(Exception):
    """``perceive`` stopped between stages because its caller no longer wants the scene."""


def perceive(views: list[RgbdView], backbone: Backbone | None,
             options: PerceptionOptions | None = None,
             should_stop: Callable[[], bool] | None = None) -> Scene:
    """The scene of ``views``. ``should_stop`` is asked after every stage: when it says
    True, PerceptionCancelledError is raised (a worker thread cannot be cancelled from
    outside, so a cancelled request stops here instead of running to the end)."""
    opts = options or PerceptionOptions()
    stage: dict[str, float] = {}
    t = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal t
        now = time.perf_counter()
        stage[name] = (now - t) * 1000
        t = now
        if should_stop is not None and should_stop():
            raise PerceptionCancelledError(f"cancelled after {name}")

    cloud, plane, is_table = fuse_views(views, opts.voxel_size_m, opts.workspace)
    lap("fusion")
    n = len(cloud.points_m)
    if n == 0:
        return Scene(cloud, np.zeros(0, np.int32), [], np.zeros((0, 0), np.float32),
                     SceneCgrs.empty(), np.array([0.0, 0.0, 1.0]), 0.0, stage,
                     empty_reason="no valid depth inside the workspace")
    pts = cloud.points_m.astype(np.float64)
    ids = segment_instances(pts, is_table, plane, normals=cloud.normals,
                            method=opts.segmentation, colors=cloud.colors)
    if any(v.instance_mask is not None for v in views):
        ids = lift_masks(pts, views)  # client masks (e.g. SAM) replace clustering
    lap("instances")
    table_normal = plane.normal if plane is not None else np.array([0.0, 0.0, 1.0])
    centre = 0.5 * (opts.workspace[0] + opts.workspace[1])
    table_z = (float(-(plane.offset + plane.normal[:2] @ centre[:2]) / plane.normal[2])
               if plane is not None else float(pts[:, 2].min()))
    descriptors = np.zeros((n, 0), np.float32)
    stack = None
    if opts.compute_descriptors and backbone is not None:
        feats = view_features(backbone, [v.rgb for v in views])
        stack = ViewStack.from_views(feats, [v.depth_m for v in views], [v.K for v in views],
                                     [v.T_world_camera for v in views])
        with torch.no_grad():
            f, _ = feature_field(torch.from_numpy(cloud.points_m), stack)
        descriptors = f.numpy().astype(np.float32)
        lap("features")
    cgrs = merge_cgrs([
        sample_antipodal_cgrs(cloud.points_m, cloud.normals, ids, table_normal, opts.cgr),
        sample_footprint_cgrs(cloud.points_m, ids, table_z, opts.cgr)], opts.cgr.max_cgrs)
    lap("cgrs")
    reason = "" if (ids > 0).any() else "no object above the table"
    return Scene(cloud, ids, summarise(pts, ids), descriptors, cgrs, table_normal, table_z,
                 stage, stack, reason)
