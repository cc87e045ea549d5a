"""Exact point-to-mesh distances without rtree (not installed): KD-tree over triangle centroids.

Used for ground truth: which object surface, and which part, a back-projected point lies on.
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import cKDTree


def closest_point_on_mesh(
    points_m: np.ndarray, mesh: trimesh.Trimesh, *, max_edge_m: float = 0.01
) -> tuple[np.ndarray, np.ndarray]:
    """(distance [N], closest triangle index into the subdivided mesh [N]) — exact.

    The mesh is subdivided to edges ≤ `max_edge_m` so triangles are compact; then for each point
    the k nearest centroids are tried, and k grows (vectorised, per pending point set) until the
    k-th centroid is farther than the best distance + the largest centroid-to-vertex radius —
    which proves no untried triangle can be closer.
    """
    vertices, faces = trimesh.remesh.subdivide_to_size(
        mesh.vertices, mesh.faces, max_edge=max_edge_m
    )
    triangles = vertices[faces]
    centroids = triangles.mean(axis=1)
    radius = float(np.linalg.norm(triangles - centroids[:, None], axis=2).max())
    tree = cKDTree(centroids)
    points = np.asarray(points_m, dtype=np.float64)
    distance = np.full(len(points), np.inf)
    triangle = np.full(len(points), -1, dtype=np.int64)
    pending = np.arange(len(points))
    k = min(8, len(triangles))
    while pending.size:
        centroid_distance, index = tree.query(points[pending], k=k)
        centroid_distance, index = (
            centroid_distance.reshape(len(pending), k),
            index.reshape(len(pending), k),
        )
        closest = trimesh.triangles.closest_point(
            triangles[index.ravel()], np.repeat(points[pending], k, axis=0)
        ).reshape(len(pending), k, 3)
        d = np.linalg.norm(closest - points[pending][:, None], axis=2)
        best = d.argmin(axis=1)
        best_d = d[np.arange(len(pending)), best]
        done = (centroid_distance[:, -1] >= best_d + radius) | (k == len(triangles))
        distance[pending[done]] = best_d[done]
        triangle[pending[done]] = index[np.arange(len(pending)), best][done]
        pending = pending[~done]
        k = min(4 * k, len(triangles))
    return distance, triangle


def point_mesh_distance(points_m: np.ndarray, mesh: trimesh.Trimesh) -> np.ndarray:
    """Unsigned distance (m) from each point to the mesh surface."""
    return closest_point_on_mesh(points_m, mesh)[0]
