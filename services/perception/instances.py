"""Instances: table plane by RANSAC, then Euclidean clustering of what stands on it; or
client masks lifted onto the cloud."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from services.perception.views import RgbdView


@dataclass
class Plane:
    normal: np.ndarray  # [3] unit, pointing up (toward the objects)
    offset: float  # n . x + offset = 0

    def height(self, points: np.ndarray) -> np.ndarray:
        return points @ self.normal + self.offset


def fit_table_plane(points: np.ndarray, threshold_m: float = 0.004, iterations: int = 256,
                    max_tilt_deg: float = 20.0, seed: int = 0) -> Plane | None:
    """RANSAC for the dominant near-horizontal plane; all hypotheses scored in one batch."""
    if len(points) < 3:
        return None
    rng = np.random.default_rng(seed)
    sample = points if len(points) <= 4000 else points[rng.choice(len(points), 4000, False)]
    tri = sample[rng.integers(0, len(sample), size=(iterations, 3))]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1)
    ok = norm > 1e-9
    n = n[ok] / norm[ok, None]
    n *= np.sign(n[:, 2:3] + 1e-12)  # up
    ok_tilt = n[:, 2] >= np.cos(np.radians(max_tilt_deg))
    n, p0 = n[ok_tilt], tri[ok][ok_tilt, 0]
    if len(n) == 0:
        return None
    d = -np.sum(n * p0, axis=1)
    inliers = np.abs(sample @ n.T + d) < threshold_m  # [S, H]
    best = int(np.argmax(inliers.sum(axis=0)))
    # Least-squares refinement on the best hypothesis' inliers over the full cloud.
    mask = np.abs(points @ n[best] + d[best]) < threshold_m
    inl = points[mask]
    centroid = inl.mean(axis=0)
    _, _, vt = np.linalg.svd(inl - centroid, full_matrices=False)
    normal = vt[2] * np.sign(vt[2, 2] + 1e-12)
    return Plane(normal, float(-normal @ centroid))


def euclidean_clusters(points: np.ndarray, radius_m: float = 0.008, min_points: int = 30,
                       ) -> np.ndarray:
    """Connected components of the radius graph; ids 1..K by size, 0 = too small."""
    if len(points) == 0:
        return np.zeros(0, np.int32)
    pairs = cKDTree(points).query_pairs(radius_m, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])),
                       shape=(len(points), len(points)))
    _, labels = connected_components(graph, directed=False)
    return _ranked_ids(labels, min_points)


def _ranked_ids(labels: np.ndarray, min_points: int) -> np.ndarray:
    """Component labels -> ids 1..K by size; components under ``min_points`` -> 0."""
    counts = np.bincount(labels)
    order = np.argsort(-counts, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    ids = (rank[labels] + 1).astype(np.int32)
    ids[counts[labels] < min_points] = 0
    return ids


def colour_distance(rgb_a: np.ndarray, rgb_b: np.ndarray) -> np.ndarray:
    """Per row, how differently two uint8 RGB colours read: the distance of their
    chromaticities (r, g, b over their sum) plus a tenth of |log| of their brightness ratio,
    so the shading across one surface counts little and a change of paint a lot."""
    a = np.asarray(rgb_a, np.float64)
    b = np.asarray(rgb_b, np.float64)
    sa, sb = a.sum(axis=1) + 3.0, b.sum(axis=1) + 3.0  # +1 per channel: black stays finite
    return (np.linalg.norm(a / sa[:, None] - b / sb[:, None], axis=1)
            + 0.1 * np.abs(np.log(sa / sb)))


def crease_clusters(points: np.ndarray, normals: np.ndarray, radius_m: float = 0.005,
                    max_concave_angle_deg: float = 15.0, bridge_radius_m: float = 0.008,
                    min_segment_points: int = 300, merge_rounds: int = 3,
                    min_points: int = 30, colors: np.ndarray | None = None,
                    max_colour_distance: float = 0.08, colour_step_m: float = 0.001,
                    ) -> np.ndarray:
    """Region growing that cuts concave creases, where touching objects meet; ids 1..K by
    size, 0 = too small.

    Points within ``radius_m`` are joined when their normals differ by less than
    ``max_concave_angle_deg`` or the pair is convex, ``(n_i - n_j) . (p_i - p_j) > 0`` (the
    normals diverge along the edge, as on the outside of one object). Segments under
    ``min_segment_points`` (pieces of one object that noisy normals cut off) then join the
    neighbour they share most ``bridge_radius_m`` edges with. Normals must point out of the
    surfaces (toward the cameras, as fused). Measured on training-split scenes:
    docs/results/segmentation.md.

    With ``colors`` (uint8 [N, 3]), a pair of a different colour (`colour_distance` above
    ``max_colour_distance``) is also cut where it is not on one continuous surface: one point
    lies more than ``colour_step_m`` off the other's tangent plane. That separates a thin
    object lying on another (a knife in a pan: parallel normals, 2 mm apart), while a tool's
    differently painted head and handle, one surface across the seam, stay joined. Parts that
    meet at a step are cut too (a thin blade entering a thicker handle of another colour)."""
    n = len(points)
    if n == 0:
        return np.zeros(0, np.int32)
    pairs = cKDTree(points).query_pairs(max(radius_m, bridge_radius_m), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    dp = points[i] - points[j]
    smooth = np.sum(normals[i] * normals[j], axis=1) > np.cos(np.radians(max_concave_angle_deg))
    convex = np.sum((normals[i] - normals[j]) * dp, axis=1) > 0
    joined = (np.einsum("ij,ij->i", dp, dp) <= radius_m**2) & (smooth | convex)
    if colors is not None:
        k = np.flatnonzero(joined)  # only pairs still joined can be cut
        ik, jk, dk = i[k], j[k], dp[k]
        off_plane = np.maximum(np.abs(np.sum(normals[ik] * dk, axis=1)),
                               np.abs(np.sum(normals[jk] * dk, axis=1)))
        joined[k] = ~((off_plane > colour_step_m)
                      & (colour_distance(colors[ik], colors[jk]) > max_colour_distance))
    _, labels = connected_components(
        coo_matrix((np.ones(int(joined.sum())), (i[joined], j[joined])), shape=(n, n)),
        directed=False)
    for _ in range(merge_rounds):
        counts = np.bincount(labels)
        a, b = labels[i], labels[j]
        cross = a != b
        a, b = a[cross], b[cross]
        small = counts < min_segment_points
        if not len(a) or not small.any():
            break
        c = len(counts)
        # Edges between segments, both directions; each small segment picks the neighbour it
        # shares most edges with (sparse row argmax), then the picks are joined transitively.
        shared = coo_matrix((np.ones(2 * len(a)), (np.r_[a, b], np.r_[b, a])),
                            shape=(c, c)).tocsr()
        has = small & (np.diff(shared.indptr) > 0)
        if not has.any():
            break
        src = np.flatnonzero(has)
        dst = np.asarray(shared[src].argmax(axis=1)).ravel()
        _, merged = connected_components(
            coo_matrix((np.ones(len(src)), (src, dst)), shape=(c, c)), directed=False)
        labels = merged[labels]
    return _ranked_ids(labels, min_points)


SEGMENTATIONS = ("euclidean", "crease", "crease_colour")
# Served since validation chose it by a pre-registered rule (docs/results/segmentation.md):
# "crease" over Euclidean clustering in clutter (205 and 203 of 240 trials against 200 and
# 201), then "crease_colour" over "crease" in the language bench (96 of 192 against 88) with
# clutter unchanged (97 of 120; the same 3 trials fail with "crease" at this code).
DEFAULT_SEGMENTATION = "crease_colour"


def check_segmentation(method: str) -> None:
    """Raises ValueError naming the accepted segmentations unless ``method`` is one."""
    if method not in SEGMENTATIONS:
        raise ValueError(f"segmentation '{method}': expected one of {', '.join(SEGMENTATIONS)}")


def segment_instances(points: np.ndarray, is_table: np.ndarray, plane: Plane | None,
                      table_clearance_m: float = 0.006, radius_m: float = 0.008,
                      min_points: int = 30, normals: np.ndarray | None = None,
                      method: str = "euclidean", colors: np.ndarray | None = None,
                      ) -> np.ndarray:
    """Instance id per point (0 = table/background): clusters of what stands on the table,
    by ``method``: "euclidean" (``radius_m`` connected components), "crease"
    (`crease_clusters`, needs ``normals``) or "crease_colour" (also cuts colour steps between
    surfaces, needs ``colors`` too)."""
    check_segmentation(method)
    above = ~is_table
    if plane is not None:
        above &= plane.height(points) > table_clearance_m
    ids = np.zeros(len(points), np.int32)
    if method in ("crease", "crease_colour"):
        if normals is None:
            raise ValueError(f"{method} segmentation needs the point normals")
        if method == "crease_colour" and colors is None:
            raise ValueError("crease_colour segmentation needs the point colours")
        ids[above] = crease_clusters(
            points[above], np.asarray(normals, np.float64)[above], min_points=min_points,
            colors=np.asarray(colors)[above] if method == "crease_colour" else None)
    else:
        ids[above] = euclidean_clusters(points[above], radius_m, min_points)
    return ids


def lift_masks(points: np.ndarray, views: list[RgbdView], depth_tolerance_m: float = 0.01,
               ) -> np.ndarray:
    """Per-point instance id by majority vote of the client masks of the views that see it
    (ties to the smaller id; points no mask sees get 0)."""
    seen_points, labels = [], []
    for v in views:
        if v.instance_mask is None:
            continue
        T_cw = np.linalg.inv(v.T_world_camera)
        cam = points @ T_cw[:3, :3].T + T_cw[:3, 3]
        z = cam[:, 2]
        h, w = v.shape
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.round(v.K[0, 0] * cam[:, 0] / z + v.K[0, 2]).astype(np.int64)
            r = np.round(v.K[1, 1] * cam[:, 1] / z + v.K[1, 2]).astype(np.int64)
        ok = (z > 0) & (u >= 0) & (u < w) & (r >= 0) & (r < h)
        idx = np.flatnonzero(ok)
        seen = np.abs(v.depth_m[r[idx], u[idx]] - z[idx]) < depth_tolerance_m
        idx = idx[seen]
        seen_points.append(idx)
        labels.append(v.instance_mask[r[idx], u[idx]].astype(np.int64))
    ids = np.zeros(len(points), np.int32)
    if not seen_points or not sum(map(len, seen_points)):
        return ids
    # Sparse votes, one count per distinct (point, label) pair: a dense [N, max_id + 1] table
    # costs gigabytes for a single large label id.
    point, label = np.concatenate(seen_points), np.concatenate(labels)
    span = int(label.max()) + 1
    pairs, votes = np.unique(point * span + label, return_counts=True)
    point, label = np.divmod(pairs, span)
    order = np.lexsort((label, -votes, point))  # per point: most votes, then smallest id
    first = order[np.r_[True, point[order[1:]] != point[order[:-1]]]]
    ids[point[first]] = label[first]
    return ids
