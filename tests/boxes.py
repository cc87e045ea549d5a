"""A box on a table with analytic antipodal CGRs: a known interface for tests."""

from __future__ import annotations

import numpy as np

BOX_SIZE_M = np.array([0.05, 0.07, 0.10])  # x, y, z; resting on the table at z = 0


def box_surface(size_m: np.ndarray, spacing_m: float = 0.004) -> tuple[np.ndarray, np.ndarray]:
    """Points and outward normals on the surface of an axis-aligned box standing on z = 0."""
    half = size_m / 2
    pts, nrm = [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            u, v = [a for a in range(3) if a != axis]
            gu = np.arange(-half[u], half[u] + 1e-9, spacing_m)
            gv = np.arange(-half[v], half[v] + 1e-9, spacing_m)
            uu, vv = np.meshgrid(gu, gv, indexing="ij")
            face = np.zeros((uu.size, 3))
            face[:, axis] = sign * half[axis]
            face[:, u], face[:, v] = uu.ravel(), vv.ravel()
            n = np.zeros_like(face)
            n[:, axis] = sign
            pts.append(face)
            nrm.append(n)
    points = np.concatenate(pts)
    points[:, 2] += half[2]
    return points, np.concatenate(nrm)


def box_cgrs(size_m: np.ndarray, n_per_pair: int = 40, seed: int = 0) -> dict[str, np.ndarray]:
    """Antipodal CGRs across the two pairs of vertical faces, approached from above and sides.

    For faces +-x: contacts on the -x face, baseline +x (width = size x), approaches -z (from
    above) and +-y (from the sides); likewise for the +-y faces.
    """
    rng = np.random.default_rng(seed)
    half = size_m / 2
    out: dict[str, list[np.ndarray]] = {"p": [], "a": [], "b": [], "w": [], "prob": []}
    for axis, other in ((0, 1), (1, 0)):
        base = np.zeros(3)
        base[axis] = 1.0
        for approach in (np.array([0, 0, -1.0]), np.eye(3)[other], -np.eye(3)[other]):
            p = np.zeros((n_per_pair, 3))
            p[:, axis] = -half[axis]
            p[:, other] = rng.uniform(-0.6, 0.6, n_per_pair) * half[other]
            # Contacts near the top for a top approach, mid-height for side approaches.
            lo, hi = (0.55, 0.9) if approach[2] < 0 else (0.3, 0.7)
            p[:, 2] = rng.uniform(lo, hi, n_per_pair) * size_m[2]
            out["p"].append(p)
            out["a"].append(np.tile(approach, (n_per_pair, 1)))
            out["b"].append(np.tile(base, (n_per_pair, 1)))
            out["w"].append(np.full(n_per_pair, size_m[axis]))
            # Prefer contacts near the face centre line (a simple, honest analytic prior).
            centred = 1 - np.abs(p[:, other]) / half[other]
            out["prob"].append(0.5 + 0.5 * centred)
    return {k: np.concatenate(v) for k, v in out.items()}
