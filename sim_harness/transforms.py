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


def random_unit_vectors(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Unit 3-vectors [*shape, 3], uniform on the sphere."""
    v = rng.normal(size=(*shape, 3))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def turn_and_shift(T: np.ndarray, turn_axes: np.ndarray, shift_dirs: np.ndarray,
                   turn_deg: float, shift_m: float, pivot_m: np.ndarray | None = None,
                   ) -> np.ndarray:
    """Poses T [N, 4, 4] turned by ``turn_deg`` about unit world axes ``turn_axes`` [N, 3]
    through ``pivot_m`` [N, 3] (default: each pose's own origin), then moved by ``shift_m``
    along unit ``shift_dirs`` [N, 3]: a pose error of exactly that size. Giving the base's
    origin as the pivot moves a second frame (the pre-grasp) rigidly with the base."""
    from scipy.spatial.transform import Rotation

    turn = Rotation.from_rotvec(turn_axes * np.radians(turn_deg)).as_matrix()
    out = np.array(T, dtype=np.float64, copy=True)
    out[:, :3, :3] = turn @ out[:, :3, :3]
    if pivot_m is not None:
        out[:, :3, 3] = pivot_m + np.einsum("nij,nj->ni", turn, out[:, :3, 3] - pivot_m)
    out[:, :3, 3] += shift_dirs * shift_m
    return out
