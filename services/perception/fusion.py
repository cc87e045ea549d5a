"""Multi-view fusion: back-projection, workspace crop, voxel downsampling, normals, outliers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from services.perception.instances import Plane, fit_table_plane
from services.perception.views import RgbdView

DEFAULT_WORKSPACE_M = (np.array([-0.35, -0.35, -0.02]), np.array([0.35, 0.35, 0.40]))


@dataclass
class FusedCloud:
    points_m: np.ndarray  # float32 [N, 3], world
    normals: np.ndarray  # float32 [N, 3], unit, oriented toward an observing camera
    colors: np.ndarray  # uint8 [N, 3]
    view_index: np.ndarray  # int32 [N]: a view that observed the point

    @classmethod
    def empty(cls) -> FusedCloud:
        return cls(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32),
                   np.zeros((0, 3), np.uint8), np.zeros(0, np.int32))


def pixel_rays(K: np.ndarray, height: int, width: int) -> np.ndarray:
    """Camera-frame rays [H*W, 3] with z = 1 for every pixel (row-major)."""
    v, u = np.divmod(np.arange(height * width, dtype=np.float32), np.float32(width))
    return np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1],
                     np.ones_like(u)], axis=1).astype(np.float32)


def backproject(depth_m: np.ndarray, K: np.ndarray, T_world_camera: np.ndarray,
                ) -> tuple[np.ndarray, np.ndarray]:
    """Valid depth pixels -> world points [M, 3] (float32) and their flat pixel indices [M]."""
    h, w = depth_m.shape
    z = depth_m.ravel()
    flat = np.flatnonzero(np.isfinite(z))
    cam = pixel_rays(K, h, w)[flat] * z[flat, None]
    R = T_world_camera[:3, :3].astype(np.float32)
    return cam @ R.T + T_world_camera[:3, 3].astype(np.float32), flat


def voxel_downsample(points: np.ndarray, voxel_m: float, *attrs: np.ndarray,
                     ) -> tuple[np.ndarray, ...]:
    """Mean point per occupied voxel; attributes take the value of the voxel's first point."""
    keys = np.floor(points / voxel_m).astype(np.int64)
    keys -= keys.min(axis=0)
    dims = keys.max(axis=0) + 1
    flat = (keys[:, 0] * dims[1] + keys[:, 1]) * dims[2] + keys[:, 2]
    _, first, inverse, counts = np.unique(flat, return_index=True, return_inverse=True,
                                          return_counts=True)
    mean = np.stack([np.bincount(inverse, weights=points[:, k]) for k in range(3)], 1)
    mean /= counts[:, None]
    return (mean, *(a[first] for a in attrs))


def estimate_normals(points: np.ndarray, k: int = 16) -> np.ndarray:
    """PCA normals from k nearest neighbours (smallest-eigenvalue eigenvector), batched."""
    k = min(k, len(points))
    _, idx = cKDTree(points).query(points, k=k)
    nb = points[idx]  # [N, k, 3]
    centred = nb - nb.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", centred, centred) / k
    _, vecs = np.linalg.eigh(cov)
    return vecs[:, :, 0]


def remove_outliers(points: np.ndarray, k: int = 8, std_ratio: float = 2.5) -> np.ndarray:
    """Keep-mask of statistical outlier removal on the mean k-NN distance."""
    if len(points) <= k:
        return np.ones(len(points), dtype=bool)
    d, _ = cKDTree(points).query(points, k=k + 1)
    mean = d[:, 1:].mean(axis=1)
    return mean <= mean.mean() + std_ratio * mean.std()


def object_surface(points: np.ndarray, view_index: np.ndarray, camera_centres_m: np.ndarray,
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Object points [N, 3] (voxelised, off the table) -> the points kept after outlier
    removal, their k-NN normals turned toward the camera that saw each point, their view
    indices, and the keep-mask over the input."""
    keep = remove_outliers(points) if len(points) > 8 else np.ones(len(points), bool)
    pts, vid = points[keep], view_index[keep]
    nrm = estimate_normals(pts) if len(pts) >= 3 else np.zeros_like(pts)
    flip = np.sum(nrm * (camera_centres_m[vid] - pts), axis=1) < 0
    nrm[flip] *= -1
    return pts, nrm, vid, keep


def fuse_views(views: list[RgbdView], voxel_m: float = 0.003,
               workspace: tuple[np.ndarray, np.ndarray] = DEFAULT_WORKSPACE_M,
               table: Plane | None = None, table_voxel_m: float = 0.01,
               table_band_m: float = 0.005) -> tuple[FusedCloud, Plane | None, np.ndarray]:
    """Fuse every view into one world-frame cloud.

    Returns the cloud, the table plane (RANSAC unless given) and a mask of its table points.
    The table is kept at ``table_voxel_m`` with the plane normal: it dominates the pixels but
    only matters for collisions, so objects get the fine voxel and k-NN normals alone.
    """
    pts, cols, vids = [], [], []
    for i, v in enumerate(views):
        p, flat = backproject(v.depth_m, v.K, v.T_world_camera)
        pts.append(p)
        cols.append(v.rgb.reshape(-1, 3)[flat])
        vids.append(np.full(len(flat), i, np.int32))
    points = np.concatenate(pts)
    colors = np.concatenate(cols)
    view_index = np.concatenate(vids)
    lo, hi = workspace
    inside = np.all((points >= lo) & (points <= hi), axis=1)
    points, colors, view_index = points[inside], colors[inside], view_index[inside]
    if len(points) < 10:
        return FusedCloud.empty(), None, np.zeros(0, bool)
    points, colors, view_index = voxel_downsample(points, voxel_m, colors, view_index)
    plane = table if table is not None else fit_table_plane(points)
    if plane is None:
        on_table = np.zeros(len(points), bool)
    else:
        h = plane.height(points)
        on_table = np.abs(h) < table_band_m
        keep = h > -3 * table_band_m  # below the table top is noise or the table's edge
        points, colors, view_index, on_table = (points[keep], colors[keep], view_index[keep],
                                                on_table[keep])
    obj = ~on_table
    centres = np.stack([v.T_world_camera[:3, 3] for v in views])
    o_pts, o_nrm, o_vid, keep = object_surface(points[obj], view_index[obj], centres)
    o_col = colors[obj][keep]
    t_pts, t_col, t_vid = voxel_downsample(points[on_table], table_voxel_m, colors[on_table],
                                           view_index[on_table]) if on_table.any() else (
        np.zeros((0, 3)), np.zeros((0, 3), np.uint8), np.zeros(0, np.int32))
    t_nrm = np.broadcast_to(plane.normal if plane is not None else np.array([0, 0, 1.0]),
                            t_pts.shape)
    cloud = FusedCloud(np.concatenate([o_pts, t_pts]).astype(np.float32),
                       np.concatenate([o_nrm, t_nrm]).astype(np.float32),
                       np.concatenate([o_col, t_col]).astype(np.uint8),
                       np.concatenate([o_vid, t_vid]).astype(np.int32))
    is_table = np.concatenate([np.zeros(len(o_pts), bool), np.ones(len(t_pts), bool)])
    return cloud, plane, is_table
