"""Perception on rendered harness scenes: geometry, normals, instances, features."""

from __future__ import annotations

import numpy as np
import torch

from services.perception.core import perceive
from services.perception.features import ViewStack, feature_field
from services.perception.fusion import fuse_views
from services.perception.instances import segment_instances
from tests.unit.perception.conftest import Rendered, render_scene


def test_fused_points_lie_on_true_surfaces(random_scene: Rendered) -> None:
    cloud, plane, is_table = fuse_views(random_scene.views)
    assert plane is not None and abs(-plane.offset - random_scene.table_z_m) < 0.003
    objects = cloud.points_m[~is_table]
    d, _ = random_scene.tree.query(objects)
    assert len(objects) > 500
    assert np.median(d) <= 0.003, np.median(d)
    table_err = np.abs(cloud.points_m[is_table, 2] - random_scene.table_z_m)
    assert np.median(table_err) <= 0.003


def test_normals_match_mesh_normals(random_scene: Rendered) -> None:
    cloud, _, is_table = fuse_views(random_scene.views)
    d, j = random_scene.tree.query(cloud.points_m[~is_table])
    near = d < 0.003
    n_est = cloud.normals[~is_table][near]
    n_gt = random_scene.gt_normals[j[near]]
    angle = np.degrees(np.arccos(np.clip(np.sum(n_est * n_gt, axis=1), -1, 1)))
    assert np.median(angle) <= 15.0, np.median(angle)


def recovered_objects(r: Rendered, points_m: np.ndarray, ids: np.ndarray,
                      bodies: np.ndarray | None = None) -> tuple[int, int]:
    """(objects recovered, objects observed): an object is observed with >= 30 fused points
    within 5 mm of its surface, recovered when one instance holds >= 70 % of them at >= 90 %
    purity."""
    d, j = r.tree.query(points_m)
    owner = np.where(d < 0.005, r.gt_body[j], -1)
    recovered = total = 0
    for b in np.unique(r.gt_body) if bodies is None else bodies:
        mine = owner == b
        if mine.sum() < 30:
            continue  # not observed enough to be segmentable
        total += 1
        inst, counts = np.unique(ids[mine], return_counts=True)
        best = inst[np.argmax(counts)]
        purity = np.mean(owner[ids == best] == b) if best > 0 else 0.0
        coverage = counts.max() / mine.sum()
        recovered += int(best > 0 and purity >= 0.9 and coverage >= 0.7)
    return recovered, total


def test_instances_recover_separated_objects_in_loose_scenes() -> None:
    recovered = total = 0
    for seed in range(10_100, 10_110):
        r = render_scene("loose", seed)
        cloud, plane, is_table = fuse_views(r.views)
        bodies = np.unique(r.gt_body)
        # Separated objects only: surfaces more than 2 cm apart.
        if len(bodies) == 2:
            from scipy.spatial import cKDTree

            a = r.gt_points[r.gt_body == bodies[0]][::20]
            gap, _ = cKDTree(r.gt_points[r.gt_body == bodies[1]]).query(a)
            if gap.min() < 0.02:
                continue
        for method in ("euclidean", "crease"):
            ids = segment_instances(cloud.points_m.astype(np.float64), is_table, plane,
                                    normals=cloud.normals, method=method)
            got, n = recovered_objects(r, cloud.points_m, ids, bodies)
            recovered += got
            total += n
    assert total >= 20
    assert recovered / total >= 0.9, (recovered, total)


def test_crease_segmentation_separates_touching_objects_in_dense_scenes() -> None:
    counts = {"euclidean": [0, 0], "crease": [0, 0]}
    for seed in range(10_100, 10_103):
        r = render_scene("dense", seed)
        cloud, plane, is_table = fuse_views(r.views)
        for method, c in counts.items():
            ids = segment_instances(cloud.points_m.astype(np.float64), is_table, plane,
                                    normals=cloud.normals, method=method)
            got, n = recovered_objects(r, cloud.points_m, ids)
            c[0] += got
            c[1] += n
    (plain, total), (crease, _) = counts["euclidean"], counts["crease"]
    assert total >= 20
    # Piles merge under distance alone; cutting concave creases recovers most objects.
    assert crease >= plain + 0.2 * total, counts
    assert crease >= 0.6 * total, counts


def test_lifted_features_agree_across_views_for_the_same_point(
        random_scene: Rendered, backbone) -> None:
    views = random_scene.views
    feats = backbone(np.stack([v.rgb for v in views]))
    cloud, _, is_table = fuse_views(views)
    pts = torch.from_numpy(cloud.points_m[~is_table])
    per_view = []
    for i in range(len(views)):
        stack = ViewStack.from_views(feats[i:i + 1], [views[i].depth_m], [views[i].K],
                                     [views[i].T_world_camera])
        f, w = feature_field(pts, stack)
        per_view.append((f, w > 0))
    same, different = [], []
    rng = np.random.default_rng(0)
    for i in range(len(views)):
        for k in range(i + 1, len(views)):
            both = (per_view[i][1] & per_view[k][1]).numpy()
            idx = np.flatnonzero(both)
            if len(idx) < 50:
                continue
            fi, fk = per_view[i][0][idx], per_view[k][0][idx]
            same.append(torch.sum(fi * fk, dim=1).numpy())
            perm = rng.permutation(len(idx))
            different.append(torch.sum(fi * fk[perm], dim=1).numpy())
    same_s, diff_s = np.concatenate(same), np.concatenate(different)
    # ROC-AUC of "same point" vs "different point" similarities: 0.5 for features that carry
    # no view-consistent information (e.g. a wrong projection), 1.0 for perfect ones. With
    # thousands of pairs the standard error is ~0.005, so 0.53 is a clear, failable margin.
    ranks = np.concatenate([same_s, diff_s]).argsort().argsort()
    auc = (ranks[:len(same_s)].sum() - len(same_s) * (len(same_s) - 1) / 2) / (
        len(same_s) * len(diff_s))
    assert len(same_s) > 1000 and auc >= 0.53, auc
    # And the field is differentiable in the points (the tracker relies on it).
    stack = ViewStack.from_views(feats, [v.depth_m for v in views], [v.K for v in views],
                                 [v.T_world_camera for v in views])
    p = pts[:100].clone().requires_grad_(True)
    f, _ = feature_field(p, stack)
    f.sum().backward()
    assert p.grad is not None and torch.isfinite(p.grad).all() and p.grad.abs().sum() > 0


def test_perceive_produces_cgrs_on_objects(random_scene: Rendered, backbone) -> None:
    scene = perceive(random_scene.views, backbone)
    assert len(scene.cgrs) > 20 and not scene.empty_reason
    d, _ = random_scene.tree.query(scene.cgrs.contact_points_m)
    assert np.median(d) < 0.004
    assert np.allclose(np.linalg.norm(scene.cgrs.approaches, axis=1), 1, atol=1e-4)
    assert np.abs(np.sum(scene.cgrs.approaches * scene.cgrs.baselines, axis=1)).max() < 1e-4
    assert scene.descriptors.shape == (len(scene.cloud.points_m), 32)
