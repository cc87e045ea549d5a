"""Scene-level CGRs A^S by analytic antipodal sampling (paper eq. prior_scene_cgr_filtered).

For sampled surface points p with outward normal n: march along -n through the object (same
instance) and take the farthest surface point q within the width window whose normal opposes
n (the far side of the object, so both fingers stay outside it). Keep pairs inside the friction
cone at mu; sample approach directions perpendicular to the baseline, biased to come from above;
probability = antipodal quality x local clearance; filter by delta_c. Any sampler with the same
signature (a learned CGR network) can replace ``sample_antipodal_cgrs``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


@dataclass
class CgrOptions:
    max_seeds: int = 1500
    min_width_m: float = 0.004
    max_width_m: float = 0.12
    friction_coefficient: float = 0.6
    ray_radius_m: float = 0.004
    approaches_per_pair: int = 3
    max_approach_tilt_deg: float = 60.0  # from straight down, within the perpendicular plane
    clearance_radius_m: float = 0.02
    min_probability: float = 0.2  # delta_c
    max_cgrs: int = 1500
    seed: int = 0


@dataclass
class SceneCgrs:
    contact_points_m: np.ndarray  # [K, 3]
    approaches: np.ndarray  # [K, 3]
    baselines: np.ndarray  # [K, 3]
    widths_m: np.ndarray  # [K]
    probabilities: np.ndarray  # [K]
    instance_ids: np.ndarray  # [K] int32
    point_indices: np.ndarray  # [K] int64

    @classmethod
    def empty(cls) -> SceneCgrs:
        z3, z1 = np.zeros((0, 3), np.float32), np.zeros(0, np.float32)
        return cls(z3, z3, z3, z1, z1, np.zeros(0, np.int32), np.zeros(0, np.int64))

    def __len__(self) -> int:
        return len(self.widths_m)


def _opposing_points(points: np.ndarray, normals: np.ndarray, inst: np.ndarray,
                     seeds: np.ndarray, opts: CgrOptions, tree: cKDTree,
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Farthest same-instance point along -n within the width window, per seed (-1 = none)."""
    step = opts.ray_radius_m
    ts = np.arange(opts.min_width_m, opts.max_width_m + 1e-9, step)  # [T]
    p, n = points[seeds], normals[seeds]
    samples = p[:, None, :] - ts[None, :, None] * n[:, None, :]  # [S, T, 3]
    d, j = tree.query(samples.reshape(-1, 3), k=1, distance_upper_bound=opts.ray_radius_m)
    d, j = d.reshape(len(seeds), len(ts)), j.reshape(len(seeds), len(ts))
    hit = np.isfinite(d)
    jj = np.where(hit, j, 0)
    cos_cone = np.cos(np.arctan(opts.friction_coefficient))
    same = inst[jj] == inst[seeds][:, None]
    opposing = np.einsum("stk,sk->st", normals[jj], n) < -cos_cone
    good = hit & same & opposing
    last = len(ts) - 1 - np.argmax(good[:, ::-1], axis=1)
    has = good.any(axis=1)
    return np.where(has, jj[np.arange(len(seeds)), last], -1), has


def sample_antipodal_cgrs(points: np.ndarray, normals: np.ndarray, instance_ids: np.ndarray,
                          table_normal: np.ndarray | None = None,
                          options: CgrOptions | None = None) -> SceneCgrs:
    opts = options or CgrOptions()
    rng = np.random.default_rng(opts.seed)
    pts = points.astype(np.float64)
    nrm = normals.astype(np.float64)
    candidates = np.flatnonzero(instance_ids > 0)
    if len(candidates) == 0:
        return SceneCgrs.empty()
    seeds = rng.choice(candidates, size=min(opts.max_seeds, len(candidates)), replace=False)
    tree = cKDTree(pts)
    q_idx, has = _opposing_points(pts, nrm, instance_ids, seeds, opts, tree)
    seeds, q_idx = seeds[has], q_idx[has]
    if len(seeds) == 0:
        return SceneCgrs.empty()
    p, q = pts[seeds], pts[q_idx]
    chord = q - p
    width = np.linalg.norm(chord, axis=1)
    ok = (width >= opts.min_width_m) & (width <= opts.max_width_m)
    baseline = chord / np.maximum(width, 1e-9)[:, None]
    # Friction cones at both contacts around the actual chord (Nguyen's antipodal test).
    cos_p = -np.sum(nrm[seeds] * baseline, axis=1)
    cos_q = np.sum(nrm[q_idx] * baseline, axis=1)
    cos_cone = np.cos(np.arctan(opts.friction_coefficient))
    ok &= (cos_p > cos_cone) & (cos_q > cos_cone)
    seeds, q_idx, p, width, baseline = seeds[ok], q_idx[ok], p[ok], width[ok], baseline[ok]
    quality = (np.minimum(cos_p[ok], cos_q[ok]) - cos_cone) / (1 - cos_cone)
    if len(seeds) == 0:
        return SceneCgrs.empty()

    # Approaches perpendicular to the baseline: the projection of "down" (-table normal) onto
    # the plane perpendicular to v_b, rotated about v_b by a sampled tilt.
    up = np.array([0.0, 0.0, 1.0]) if table_normal is None else np.asarray(table_normal, float)
    down = -up
    ref = down - np.sum(baseline * down, axis=1, keepdims=True) * baseline
    degenerate = np.linalg.norm(ref, axis=1) < 0.3  # vertical baseline: approach sideways
    side = np.cross(baseline, up)
    ref[degenerate] = side[degenerate]
    ref /= np.linalg.norm(ref, axis=1, keepdims=True)
    k = opts.approaches_per_pair
    tilt = np.radians(opts.max_approach_tilt_deg)
    angles = np.concatenate([np.zeros((len(seeds), 1)),
                             rng.uniform(-tilt, tilt, size=(len(seeds), k - 1))], axis=1)
    other = np.cross(baseline, ref)
    approach = (np.cos(angles)[..., None] * ref[:, None] + np.sin(angles)[..., None]
                * other[:, None])  # [S, k, 3]
    # Clearance: scene points of other instances (or the table) in a sphere behind the contact
    # pair centre along -approach, where the palm and fingers travel.
    centre = p + 0.5 * width[:, None] * baseline
    probe = centre[:, None] - approach * (opts.clearance_radius_m + 0.5 * width[:, None, None])
    nb = tree.query_ball_point(probe.reshape(-1, 3), opts.clearance_radius_m,
                               return_length=True).reshape(len(seeds), k)
    clearance = 1.0 / (1.0 + nb / 10.0)
    upness = np.clip(-(approach @ up), 0, 1)  # prefer approaching from above
    prob = quality[:, None] * clearance * (0.5 + 0.5 * upness)
    flat = prob.ravel()
    keep = np.flatnonzero(flat >= opts.min_probability)
    keep = keep[np.argsort(-flat[keep], kind="stable")][: opts.max_cgrs]
    s, a = np.divmod(keep, k)
    return SceneCgrs(
        contact_points_m=p[s].astype(np.float32), approaches=approach[s, a].astype(np.float32),
        baselines=baseline[s].astype(np.float32), widths_m=width[s].astype(np.float32),
        probabilities=flat[keep].astype(np.float32),
        instance_ids=instance_ids[seeds[s]].astype(np.int32),
        point_indices=seeds[s].astype(np.int64))
