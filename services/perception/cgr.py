"""Scene-level CGRs A^S by analytic antipodal sampling (paper eq. prior_scene_cgr_filtered).

For sampled surface points p with outward normal n: march along -n through the object (same
instance) and take the farthest surface point q within the width window whose normal opposes
n (the far side of the object, so both fingers stay outside it). Keep pairs inside the friction
cone at mu; sample approach directions perpendicular to the baseline, biased to come from above;
probability = antipodal quality x local clearance; filter by delta_c. Any sampler with the same
signature (a learned CGR network) can replace ``sample_antipodal_cgrs``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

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
    lever_scale_m: float = 0.04  # lever arm at which the balance term halves
    min_probability: float = 0.1  # delta_c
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

    def take(self, rows: np.ndarray) -> SceneCgrs:
        """The CGRs at ``rows`` (indices or a boolean mask), every field alike."""
        return SceneCgrs(**{f.name: getattr(self, f.name)[rows] for f in fields(self)})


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
    # A baseline parallel to "up" has no unique sideways direction: take any perpendicular.
    flat = np.linalg.norm(side, axis=1) < 1e-6
    side[flat] = np.cross(baseline[flat], np.array([1.0, 0.0, 0.0]))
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
    # Gravity twists the object about the contact axis by its lever arm: the distance from the
    # instance centroid (a centre-of-mass estimate) to the line through both contacts.
    inst = instance_ids[seeds]
    counts = np.bincount(instance_ids, minlength=inst.max() + 1).astype(np.float64)
    centroid = np.stack([np.bincount(instance_ids, weights=pts[:, k],
                                     minlength=len(counts)) for k in range(3)], 1)
    centroid /= np.maximum(counts, 1)[:, None]
    rel = centroid[inst] - centre
    lever = np.linalg.norm(rel - np.sum(rel * baseline, axis=1, keepdims=True) * baseline,
                           axis=1)
    balance = 1.0 / (1.0 + (lever / opts.lever_scale_m) ** 2)
    prob = quality[:, None] * clearance * (0.5 + 0.5 * upness) * balance[:, None]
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


def sample_footprint_cgrs(points: np.ndarray, instance_ids: np.ndarray, table_z_m: float,
                          options: CgrOptions | None = None, slice_m: float = 0.01,
                          base_probability: float = 0.5) -> SceneCgrs:
    """Top-down CGRs across each instance's footprint, for what the normals miss.

    Flat and thin objects lying on the table (a spatula, a knife) show the cameras mostly
    upward normals, so the normal-based sampler finds no opposing walls. Here each instance's
    footprint is sliced along its principal axes; each slice gives a pinch across it: contacts
    at its two extremes at mid-height, baseline across, approach straight down.
    """
    opts = options or CgrOptions()
    out: list[tuple[np.ndarray, ...]] = []
    for inst in np.unique(instance_ids[instance_ids > 0]).tolist():
        idx = np.flatnonzero(instance_ids == inst)
        pts = points[idx].astype(np.float64)
        xy = pts[:, :2]
        centre = xy.mean(axis=0)
        _, _, vt = np.linalg.svd(xy - centre, full_matrices=False)
        for along, across in ((vt[0], vt[1]), (vt[1], vt[0])):
            s_along = (xy - centre) @ along
            s_across = (xy - centre) @ across
            bins = np.floor((s_along - s_along.min()) / slice_m).astype(np.int64)
            nb = int(bins.max()) + 1
            lo = np.full(nb, np.inf)
            hi = np.full(nb, -np.inf)
            top = np.full(nb, -np.inf)
            np.minimum.at(lo, bins, s_across)
            np.maximum.at(hi, bins, s_across)
            np.maximum.at(top, bins, pts[:, 2])
            count = np.bincount(bins, minlength=nb)
            width = hi - lo
            ok = (count >= 5) & (width >= opts.min_width_m) & (width <= opts.max_width_m)
            if not ok.any():
                continue
            b = np.flatnonzero(ok)
            mid_along = s_along.min() + (b + 0.5) * slice_m
            z = table_z_m + 0.5 * (top[b] - table_z_m)
            xy_c = centre + mid_along[:, None] * along + lo[b][:, None] * across
            contact = np.column_stack([xy_c, z])
            base = np.tile(np.append(across, 0.0), (len(b), 1))
            # Slices near the footprint centre hold best (smaller torque when lifted).
            centred = 1 - np.abs(mid_along) / (np.abs(s_along).max() + 1e-9)
            prob = base_probability * (0.5 + 0.5 * centred)
            out.append((contact, base, width[b], prob, np.full(len(b), inst)))
    if not out:
        return SceneCgrs.empty()
    contact, base, width, prob, inst_ids = (np.concatenate(a) for a in zip(*out, strict=True))
    approach = np.tile([0.0, 0.0, -1.0], (len(width), 1))
    return SceneCgrs(contact.astype(np.float32), approach.astype(np.float32),
                     base.astype(np.float32), width.astype(np.float32), prob.astype(np.float32),
                     inst_ids.astype(np.int32), np.full(len(width), -1, np.int64))


def sample_instance_cgrs(points: np.ndarray, normals: np.ndarray, instance_ids: np.ndarray,
                         instance_id: int, table_normal: np.ndarray | None, table_z_m: float,
                         options: CgrOptions | None = None) -> SceneCgrs:
    """The scene's samplers on one instance alone. A scene shares ``max_seeds`` among all its
    instances (a few hundred each in clutter); here every seed lies on this one, and the
    other instances' points still count against clearance."""
    opts = options or CgrOptions()
    only = np.where(instance_ids == instance_id, instance_ids, 0)
    return merge_cgrs([sample_antipodal_cgrs(points, normals, only, table_normal, opts),
                       sample_footprint_cgrs(points, only, table_z_m, opts)], opts.max_cgrs)


def merge_cgrs(parts: list[SceneCgrs], max_cgrs: int) -> SceneCgrs:
    """Concatenate CGR sets and keep the ``max_cgrs`` most probable."""
    keep = [p for p in parts if len(p)]
    if not keep:
        return SceneCgrs.empty()
    cat = SceneCgrs(**{f.name: np.concatenate([getattr(p, f.name) for p in keep])
                       for f in fields(SceneCgrs)})
    return cat.take(np.argsort(-cat.probabilities, kind="stable")[:max_cgrs])
