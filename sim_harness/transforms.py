"""Rigid transforms: quaternions are (x, y, z, w) like PyBullet; matrices are 4x4 homogeneous."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def quat_xyzw_to_matrix(q_xyzw: ArrayLike) -> np.ndarray:
    """3x3 rotation from a (normalised on the fly) quaternion (x, y, z, w)."""
    x, y, z, w = np.asarray(q_xyzw, dtype=np.float64) / np.linalg.norm(q_xyzw)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def pose_to_matrix(position_m: ArrayLike, q_xyzw: ArrayLike) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = quat_xyzw_to_matrix(q_xyzw)
    T[:3, 3] = np.asarray(position_m, dtype=np.float64)
    return T


def transform_points(T_a_b: np.ndarray, points_b: np.ndarray) -> np.ndarray:
    """Map [N,3] points from frame b to frame a."""
    return points_b @ T_a_b[:3, :3].T + T_a_b[:3, 3]


def random_quaternion_xyzw(rng: np.random.Generator) -> np.ndarray:
    """Uniform on SO(3) (normalised 4-D Gaussian), w ≥ 0 for a canonical sign."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return q if q[3] >= 0 else -q
