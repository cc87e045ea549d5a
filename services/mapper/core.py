"""Grasp mapper core (base policy stage 1): CGRs + hand -> candidate hand poses.

Pure numpy; no gRPC. For each CGR a = (p_c, v_a, v_b, p, w):

* World PCF (paper eq. base_world_pcf): ``wT_pcf = [v_b, v_a x v_b, v_a | p_c + w/2 v_b]``.
  p_c is the contact on side A, v_b the closing direction from side A toward side B.
* For each allowed grasp type tau with w in its range: ``T_world_base = wT_pcf bT_pcf(w,tau)^-1``
  and ``q = q*(w, tau)`` from the hand's lookup table (eq. base_hand_pose_from_pcf).
* Depth offsets d (default 5 values in [0, 0.05] m): the hand is translated by ``+d v_a``,
  i.e. along the approach, deeper onto the object. d = 0 puts the PCF (the fingers' contact
  plane) on the CGR contact; larger d pushes the palm toward the object, so the contacts
  land d further along the approach than p_c.
* Optional table-skimming depth (``table_skim_clearance_m``, off by default): one more depth
  per (CGR, type), the deepest at which the lowest collision sphere of the closed grasp and of
  the open preshape still clears the table, solved in closed form (the hand moves rigidly
  along v_a); with ``table_skim_fallback_only`` only where no fixed depth survives.
* The pre-grasp pose is the grasp pose moved back by ``pregrasp_offset_m`` along -v_a.
* Collision filter: the hand's collision spheres (interpolated from the lookup table) are
  tested against a narrow-band distance field of the scene cloud and against the table
  plane. The object being grasped is part of the scene cloud and the fingers touch it by
  design, so a sphere only counts as colliding when scene points penetrate it deeper than
  ``collision_margin_m`` (default 4 mm), i.e. distance(centre, cloud) < radius - margin.
  The distance field is a voxel grid (``voxel_size_m``, 6 mm) that stores, per voxel, the
  nearest occupied voxel's representative point (the mean of the cloud points in it, which
  lies on the surface for locally flat patches); a query returns the exact distance to that
  point. It can overestimate the true distance by up to about voxel_size * sqrt(3) when the
  nearest point sits in another voxel, typically far less (median error < 1.5 mm on
  surface clouds, see the unit tests). Table: a sphere collides when its centre lies less than
  ``radius - table_margin_m`` above the plane. When a table is given, cloud points within
  ``table_point_band_m`` of it are dropped from the field (the plane test covers them).
* Contacts on the object: with an object cloud, a CGR contact farther than
  ``object_contact_tolerance_m`` (2 cm) from it, or from the column under it down to the table,
  is refused as input error rather than mapped into empty space (`contacts_off_object`).
* Approach cone: keep a CGR when ``angle(v_a, approach_cone_axis) <= max angle``. The hand
  moves along v_a, so "never from below the table" is axis = (0, 0, -1) (moving down) with
  max angle pi/2 (any approach that does not move upward).

Everything is vectorised over CGRs x depths x spheres; the only Python loop is over grasp
types (and a short loop over voxel-neighbourhood offsets when building the distance field).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from services.hands.model import HandModel

UNIT_TOLERANCE = 1e-3  # |norm - 1| allowed for approach/baseline
ORTHO_TOLERANCE = 0.1  # |v_a . v_b| allowed (about 84 deg minimum angle)


class MapperInputError(ValueError):
    """Invalid mapper input; ``field`` is the path of the offending input, e.g.
    ``cgrs[3].approach``."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


@dataclass
class CGRs:
    """Contact grasp representations (paper eq. base_cgr_definition), world frame."""

    contact_point_m: np.ndarray  # [N, 3]
    approach: np.ndarray  # [N, 3] unit, palm -> object
    baseline: np.ndarray  # [N, 3] unit, closing direction (side A -> side B)
    width_m: np.ndarray  # [N]
    probability: np.ndarray  # [N] in [0, 1]

    def __len__(self) -> int:
        return int(np.asarray(self.width_m).shape[0])


@dataclass
class MapperConstraints:
    allowed_grasp_types: list[str] | None = None  # None: all types of the hand
    width_range_m: tuple[float, float] | None = None  # CGR width filter; hi = inf: no upper
    approach_cone_axis: np.ndarray | None = None  # unit, world frame
    approach_cone_max_angle_rad: float = np.pi / 2
    max_candidates: int | None = None


@dataclass
class MapperOptions:
    # The paper's five depths 0..0.05 m along the approach, plus two shallower ones (contacts
    # 1-2 cm higher on the object) so low objects can be pinched without the fingertips
    # reaching the table; those rank after all regular ones.
    depths_m: np.ndarray = field(default_factory=lambda: np.array(
        [-0.02, -0.01, 0.0, 0.0125, 0.025, 0.0375, 0.05]))
    # Contacts raised by a negative depth offset must still lie on the object's surface
    # (within this), or the fingers would close on air above it (checked when the object
    # cloud is given).
    surface_tolerance_m: float = 0.006
    # With an object cloud, a CGR contact farther than this from the object is refused (a
    # shifted frame or wrong units, not a grasp). A surface sampled from the true shape sits
    # within a voxel (perception 3 mm, mapper 6 mm) or a 1 cm client grid's half-diagonal
    # (7 mm) of the cloud; 2 cm leaves room for a client's own resampling. With a table the
    # object also spans the column under its points (`contacts_off_object`).
    object_contact_tolerance_m: float = 0.02
    collision_margin_m: float = 0.004
    voxel_size_m: float = 0.006
    table_margin_m: float = 0.0
    table_point_band_m: float = 0.005
    pregrasp_offset_m: float = 0.10
    check_collisions: bool = True
    # A hand must be able to open wider than the object before closing on it: CGRs wider than
    # a type's max width minus this margin are not mapped to that type.
    opening_margin_m: float = 0.01
    # The preshape is the same type's table entry this much wider (capped at its range): the
    # hand approaches open just enough and closes along its own synergy.
    preshape_extra_width_m: float = 0.03
    # Low objects: besides the fixed depths, each candidate also gets the deepest depth at
    # which its lowest finger (closed or open) still clears the table by this much, when that
    # depth falls between the fixed ones. Fixed 1-2.5 cm steps skip it, and for an object
    # 1-2 cm tall it is often the only depth whose fingertips reach the object without
    # touching the table. None (default): fixed depths only; 0.001 m is the setting tried in
    # validation clutter (`table_skim_options`, docs/results/table_skim_depth.md).
    table_skim_clearance_m: float | None = None
    # ... and only for a (CGR, type) none of whose fixed depths survives every check, so
    # objects the fixed depths already serve keep their candidates unchanged.
    table_skim_fallback_only: bool = True


@dataclass
class MappedGrasps:
    """Candidates sorted by score (descending), K rows."""

    hand: str
    joint_names: list[str]
    grasp_type_names: list[str]  # per hand type index
    cgr_index: np.ndarray  # [K] int
    grasp_type_index: np.ndarray  # [K] int
    depth_m: np.ndarray  # [K]
    T_world_base: np.ndarray  # [K, 4, 4]
    T_world_pregrasp: np.ndarray  # [K, 4, 4]
    q_full: np.ndarray  # [K, n]
    q_preshape: np.ndarray  # [K, n] open preshape the hand approaches with
    score: np.ndarray  # [K] (= CGR probability)
    generated: int  # (cgr, type, depth) with the CGR width inside the type's range
    rejected_constraints: int  # of those, removed by request constraints
    rejected_collision: int  # of the rest, removed by scene/table collision
    truncated: int  # valid candidates dropped by max_candidates

    def __len__(self) -> int:
        return int(self.cgr_index.shape[0])


# ---------------------------------------------------------------------- validation


def _as_array(x: object, name: str, shape_tail: tuple[int, ...]) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise MapperInputError(name, "must be numeric") from exc
    if a.ndim != 1 + len(shape_tail) or a.shape[1:] != shape_tail:
        want = "[N" + "".join(f", {s}" for s in shape_tail) + "]"
        raise MapperInputError(name, f"expected shape {want}, got {list(a.shape)}")
    return a


def _first_bad(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[0])


def validate_cgrs(cgrs: CGRs) -> tuple[np.ndarray, ...]:
    p = _as_array(cgrs.contact_point_m, "cgrs.contact_point_m", (3,))
    va = _as_array(cgrs.approach, "cgrs.approach", (3,))
    vb = _as_array(cgrs.baseline, "cgrs.baseline", (3,))
    w = _as_array(cgrs.width_m, "cgrs.width_m", ())
    pr = _as_array(cgrs.probability, "cgrs.probability", ())
    n = p.shape[0]
    for name, a in (("approach", va), ("baseline", vb), ("width_m", w), ("probability", pr)):
        if a.shape[0] != n:
            raise MapperInputError(f"cgrs.{name}", f"has {a.shape[0]} rows, contact_point_m {n}")
    for name, a in (
        ("contact_point_m", p),
        ("approach", va),
        ("baseline", vb),
        ("width_m", w),
        ("probability", pr),
    ):
        # Reduce over the trailing axes rather than reshape(n, -1), which fails for n = 0.
        bad = ~np.isfinite(a).all(axis=tuple(range(1, a.ndim)))
        if bad.any():
            raise MapperInputError(f"cgrs[{_first_bad(bad)}].{name}", "contains NaN or inf")
    for name, a in (("approach", va), ("baseline", vb)):
        bad = np.abs(np.linalg.norm(a, axis=1) - 1.0) > UNIT_TOLERANCE
        if bad.any():
            i = _first_bad(bad)
            raise MapperInputError(
                f"cgrs[{i}].{name}", f"must be a unit vector (norm {np.linalg.norm(a[i]):.4f})"
            )
    bad = np.abs(np.sum(va * vb, axis=1)) > ORTHO_TOLERANCE
    if bad.any():
        raise MapperInputError(
            f"cgrs[{_first_bad(bad)}].baseline",
            "must be orthogonal to approach (|v_a . v_b| > 0.1)",
        )
    if (w < 0).any():
        raise MapperInputError(f"cgrs[{_first_bad(w < 0)}].width_m", "must be >= 0")
    bad = (pr < 0) | (pr > 1)
    if bad.any():
        raise MapperInputError(f"cgrs[{_first_bad(bad)}].probability", "must lie in [0, 1]")
    # Re-orthogonalise the baseline so the world PCF is exactly a rotation.
    vb = vb - np.sum(va * vb, axis=1, keepdims=True) * va
    vb /= np.linalg.norm(vb, axis=1, keepdims=True)
    va = va / np.linalg.norm(va, axis=1, keepdims=True)
    return p, va, vb, w, pr


def unit_vector(v: np.ndarray) -> np.ndarray:
    """``v / |v|`` for any finite non-zero ``v``: scaled by its largest component first, so
    the norm neither overflows (components near 1e308) nor underflows (subnormals)."""
    v = v / np.abs(v).max()
    return v / np.linalg.norm(v)


def _table_plane(table: float | np.ndarray | None) -> np.ndarray | None:
    """Plane (n, d) with n . x + d = 0 and n pointing to the free side, or None."""
    if table is None:
        return None
    a = np.asarray(table, dtype=np.float64).ravel()
    if a.size == 1:
        if not np.isfinite(a[0]):
            raise MapperInputError("table", "height must be finite")
        return np.array([0.0, 0.0, 1.0, -a[0]])
    if a.size != 4 or not np.isfinite(a).all():
        raise MapperInputError("table", "expected a height or plane coefficients (a, b, c, d)")
    norm = np.linalg.norm(a[:3])
    if norm < 1e-9:
        raise MapperInputError("table", "plane normal must be non-zero")
    return a / norm


def contacts_off_object(contacts: np.ndarray, object_points: np.ndarray,
                        plane: np.ndarray | None, tolerance_m: float) -> np.ndarray:
    """[N] True where a contact lies farther than ``tolerance_m`` from the object.

    The object is its points and, when the table ``plane`` is known, the column between them
    and the table: cameras mostly see an object's top, and a contact on a wall they missed is
    still on the object (perception's footprint CGRs sit at mid-height of it). In that column
    a contact must lie within the tolerance of a point across the table normal and between the
    table and the object's top along it."""
    from scipy.spatial import cKDTree  # imported here: only requests with an object pay

    obj = np.asarray(object_points, dtype=np.float64)
    c = np.asarray(contacts, dtype=np.float64)
    if len(c) == 0 or len(obj) == 0:
        return np.zeros(len(c), dtype=bool)
    d, _ = cKDTree(obj).query(c, distance_upper_bound=tolerance_m)  # inf beyond it
    off = ~(d <= tolerance_m)
    if plane is None or not off.any():
        return off
    n = plane[:3]
    u = np.cross(n, np.eye(3)[int(np.argmin(np.abs(n)))])  # any axis not parallel to n
    u /= np.linalg.norm(u)
    across = np.stack([u, np.cross(n, u)], axis=1)  # [3, 2] in-plane basis
    d2, _ = cKDTree(obj @ across).query(c[off] @ across, distance_upper_bound=tolerance_m)
    h = c[off] @ n + plane[3]
    top = float((obj @ n).max() + plane[3])
    column = (d2 <= tolerance_m) & (h >= -tolerance_m) & (h <= top + tolerance_m)
    off[np.flatnonzero(off)[column]] = False
    return off


# ---------------------------------------------------------------------- distance field


# The distance field is a dense grid over the cloud's bounding box (8 bytes per cell), so its
# memory grows with the cube of the extent: cap it (~540 MB) rather than let a stray far point
# exhaust the host. A 2 m cube at the default 6 mm voxel needs about 41 M cells.
MAX_GRID_CELLS = 1 << 26


class GridTooLargeError(ValueError):
    """The cloud's bounding box needs more than ``MAX_GRID_CELLS`` voxels."""


class SceneDistanceField:
    """Narrow-band voxel distance field of a point cloud (see module docstring)."""

    def __init__(self, points: np.ndarray, voxel_size_m: float, band_m: float) -> None:
        self.h = float(voxel_size_m)
        pts = np.asarray(points, dtype=np.float64)
        self.empty = pts.shape[0] == 0
        if self.empty:
            return
        pad = band_m + 2 * self.h
        self.origin = pts.min(axis=0) - pad
        # Sized in float first: an int64 cast of a huge extent wraps negative.
        dims = np.ceil((pts.max(axis=0) + pad - self.origin) / self.h) + 1
        if not np.prod(dims) <= MAX_GRID_CELLS:
            extent = pts.max(axis=0) - pts.min(axis=0)
            raise GridTooLargeError(
                f"extent {np.round(extent, 3).tolist()} m needs {np.prod(dims):.3g} voxels of "
                f"{self.h * 1000:g} mm (max {MAX_GRID_CELLS})")
        self.dims = dims.astype(np.int64)
        vox = np.floor((pts - self.origin) / self.h).astype(np.int64)
        strides = np.array([self.dims[1] * self.dims[2], self.dims[2], 1], dtype=np.int64)
        flat = vox @ strides
        occ, inverse, counts = np.unique(flat, return_inverse=True, return_counts=True)
        rep = np.stack([np.bincount(inverse, weights=pts[:, k]) for k in range(3)], 1)
        self.rep = (rep / counts[:, None]).astype(np.float32)
        # Offsets sorted by length: the first occupied voxel to reach a voxel is (up to the
        # voxel quantisation) its nearest, so one gather/scatter per offset suffices and no
        # per-element distances are computed while building.
        r_vox = int(np.ceil(band_m / self.h + 0.87))
        rng = np.arange(-r_vox, r_vox + 1)
        offs = np.stack(np.meshgrid(rng, rng, rng, indexing="ij"), -1).reshape(-1, 3)
        length = np.linalg.norm(offs, axis=1) * self.h
        keep = length <= band_m + 0.87 * self.h
        offs, length = offs[keep], length[keep]
        order = np.argsort(length, kind="stable")
        offs, length = offs[order], length[order]
        size = int(np.prod(self.dims))
        best = np.full(size, np.inf, dtype=np.float32)
        self.nearest = np.full(size, -1, dtype=np.int32)
        ids = np.arange(len(occ), dtype=np.int32)
        for o, d in zip(offs @ strides, length, strict=True):
            target = occ + int(o)
            free = self.nearest[target] < 0
            t = target[free]
            self.nearest[t] = ids[free]
            best[t] = d
        self.best = best
        self.strides32 = strides.astype(np.int32)
        self.dims32 = self.dims.astype(np.int32)
        self.origin32 = self.origin.astype(np.float32)
        self.inv_h = np.float32(1.0 / self.h)

    def distance(self, centres: np.ndarray) -> np.ndarray:
        """Distance estimate from each centre [..., 3] to the cloud; inf outside the band."""
        shape = centres.shape[:-1]
        if self.empty:
            return np.full(shape, np.inf, dtype=np.float32)
        c = centres.reshape(-1, 3).astype(np.float32)
        nid = self.nearest[self._flat_index(c)]
        has = nid >= 0
        out = np.full(c.shape[0], np.inf, dtype=np.float32)
        out[has] = np.linalg.norm(c[has] - self.rep[nid[has]], axis=1)
        return out.reshape(shape)

    def _flat_index(self, c: np.ndarray) -> np.ndarray:
        # Clipping is exact: the padding keeps border voxels outside the band (nearest = -1).
        vox = ((c - self.origin32) * self.inv_h).astype(np.int32)
        np.clip(vox, 0, self.dims32 - 1, out=vox)
        return vox @ self.strides32

    def collides(
        self, c0: np.ndarray, shift: np.ndarray, threshold_m: np.ndarray, chunk: int = 16
    ) -> np.ndarray:
        """For candidates with sphere centres ``c0[k] + shift[k]`` (c0 [K, S, 3], shift
        [K, 3]), True where any sphere s has cloud distance < threshold_m[s].

        Spheres are tested in chunks, largest first, and candidates already rejected are
        skipped; a sphere whose voxel lies farther than threshold + h sqrt(3) (voxel-centre
        metric) from every occupied voxel is free without touching the representative points."""
        K, S = c0.shape[:2]
        hit = np.zeros(K, dtype=bool)
        if self.empty or K == 0:
            return hit
        order = np.argsort(-threshold_m, kind="stable")
        slack = np.float32(1.74 * self.h)
        for s0 in range(0, S, chunk):
            alive = np.flatnonzero(~hit)
            if alive.size == 0:
                break
            sel = order[s0 : s0 + chunk]
            c = (c0[alive][:, sel] + shift[alive][:, None]).reshape(-1, 3)
            flat = self._flat_index(c)
            thr = np.broadcast_to(threshold_m[sel], (alive.size, sel.size)).ravel()
            near = np.flatnonzero(self.best[flat] < thr + slack)
            if near.size == 0:
                continue
            nid = self.nearest[flat[near]]
            d = np.linalg.norm(c[near] - self.rep[nid], axis=1)
            bad = near[d < thr[near]] // sel.size
            hit[alive[bad]] = True
        return hit


# ---------------------------------------------------------------------- mapping


def world_pcf(p: np.ndarray, va: np.ndarray, vb: np.ndarray, w: np.ndarray) -> np.ndarray:
    """wT_pcf [N, 4, 4] = [v_b, v_a x v_b, v_a | p_c + w/2 v_b] (paper eq. base_world_pcf)."""
    T = np.zeros((p.shape[0], 4, 4))
    T[:, :3, 0] = vb
    T[:, :3, 1] = np.cross(va, vb)
    T[:, :3, 2] = va
    T[:, :3, 3] = p + 0.5 * w[:, None] * vb
    T[:, 3, 3] = 1.0
    return T


def _invert_rigid(T: np.ndarray) -> np.ndarray:
    out = np.zeros_like(T)
    Rt = np.swapaxes(T[:, :3, :3], 1, 2)
    out[:, :3, :3] = Rt
    out[:, :3, 3] = -np.einsum("nij,nj->ni", Rt, T[:, :3, 3])
    out[:, 3, 3] = 1.0
    return out


TABLE_SKIM_MODES = ("off", "fallback", "all")
TABLE_SKIM_CLEARANCE_M = 0.001


def table_skim_options(mode: str) -> dict[str, float | bool | None]:
    """`MapperOptions` fields for a table-skim mode: ``off`` (fixed depths only),
    ``fallback`` (the skim depth where no fixed depth of a (CGR, type) survives) or ``all``.
    Raises ValueError naming the accepted modes."""
    if mode not in TABLE_SKIM_MODES:
        raise ValueError(f"table skim mode '{mode}': expected one of {', '.join(TABLE_SKIM_MODES)}")
    return {"table_skim_clearance_m": None if mode == "off" else TABLE_SKIM_CLEARANCE_M,
            "table_skim_fallback_only": mode != "all"}


def _table_skim_depth(spheres_w0: list[np.ndarray], radii_m: np.ndarray,
                      approach: np.ndarray, plane: np.ndarray, depths_m: np.ndarray,
                      clearance_m: float) -> np.ndarray:
    """[n] the deepest depth (m) at which every collision sphere (world centres at depth 0,
    one [n, S, 3] array per hand configuration: closed, open) clears the table plane by
    ``clearance_m``; NaN where it is not strictly between the fixed ``depths_m`` (1 mm from
    each), or the approach does not descend toward the table.

    The hand moves rigidly along the approach, so its lowest sphere decides: clearance at
    depth d = lowest(0) + d (v_a . n), solved for d in closed form."""
    n_up = plane[:3]
    lowest = np.min([(c @ n_up + plane[3] - radii_m).min(axis=1) for c in spheres_w0], axis=0)
    descent = approach @ n_up  # < 0: deeper moves the hand toward the table
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.where(descent < -1e-3, (lowest - clearance_m) / -descent, np.nan)
    inside = (d > depths_m.min()) & (d < depths_m.max()) & (
        np.abs(d[:, None] - depths_m[None]).min(axis=1, initial=np.inf) > 1e-3)
    return np.where(inside, d, np.nan)


def map_grasps(
    cgrs: CGRs,
    hand: HandModel,
    scene_cloud_m: np.ndarray | None = None,
    table: float | np.ndarray | None = None,
    constraints: MapperConstraints | None = None,
    options: MapperOptions | None = None,
    object_cloud_m: np.ndarray | None = None,
) -> MappedGrasps:
    """Map CGRs to candidate hand grasps (T_world_base, q_full) for ``hand``."""
    cons = constraints or MapperConstraints()
    opt = options or MapperOptions()
    p, va, vb, w, prob = validate_cgrs(cgrs)
    n_cgr = p.shape[0]
    plane = _table_plane(table)
    depths = np.asarray(opt.depths_m, dtype=np.float64).ravel()
    if depths.size == 0 or not np.isfinite(depths).all():
        raise MapperInputError("options.depths_m", "must be a non-empty finite list")
    type_names = hand.grasp_type_names
    allowed = np.ones(len(type_names), dtype=bool)
    if cons.allowed_grasp_types is not None:
        for i, name in enumerate(cons.allowed_grasp_types):
            if name not in type_names:
                raise MapperInputError(
                    f"constraints.allowed_grasp_types[{i}]",
                    f"hand '{hand.name}' has no grasp type '{name}'",
                )
        allowed = np.isin(type_names, list(cons.allowed_grasp_types))
    cgr_ok = np.ones(n_cgr, dtype=bool)
    if cons.width_range_m is not None:
        lo, hi = cons.width_range_m
        # hi = inf is an open upper bound (the wire's max_width_m = 0); lo must be a number.
        if not (np.isfinite(lo) and 0 <= lo <= hi):
            raise MapperInputError("constraints.width_range_m",
                                   "need finite 0 <= min <= max (max may be inf)")
        cgr_ok &= (w >= lo) & (w <= hi)
    if cons.approach_cone_axis is not None:
        axis = np.asarray(cons.approach_cone_axis, dtype=np.float64).ravel()
        if axis.shape != (3,) or not np.isfinite(axis).all() or not np.abs(axis).max() > 0:
            raise MapperInputError("constraints.approach_cone_axis", "must be a non-zero 3-vector")
        axis = unit_vector(axis)
        cgr_ok &= va @ axis >= np.cos(cons.approach_cone_max_angle_rad) - 1e-12
    if cons.max_candidates is not None and cons.max_candidates < 0:
        raise MapperInputError("constraints.max_candidates", "must be >= 0")

    field_ = None
    if opt.check_collisions and scene_cloud_m is not None:
        cloud = np.asarray(scene_cloud_m, dtype=np.float64)
        if cloud.ndim != 2 or cloud.shape[1] != 3:
            raise MapperInputError(
                "scene_cloud_m", f"expected shape [M, 3], got {list(cloud.shape)}"
            )
        bad = ~np.isfinite(cloud).all(axis=1)
        if bad.any():
            raise MapperInputError(f"scene_cloud_m[{_first_bad(bad)}]", "contains NaN or inf")
        if plane is not None:
            cloud = cloud[cloud @ plane[:3] + plane[3] > opt.table_point_band_m]
        band = float(hand.sphere_radius_m.max()) - opt.collision_margin_m
        try:
            field_ = SceneDistanceField(cloud.astype(np.float32), opt.voxel_size_m,
                                        max(band, 0.0))
        except GridTooLargeError as exc:
            raise MapperInputError("scene_cloud_m", str(exc)) from exc
    check_table = opt.check_collisions and plane is not None
    object_field = None
    if object_cloud_m is not None and len(object_cloud_m):
        obj = np.asarray(object_cloud_m, dtype=np.float32)
        if obj.ndim != 2 or obj.shape[1] != 3 or not np.isfinite(obj).all():
            raise MapperInputError("object_cloud_m", "expected finite points of shape [N, 3]")
        try:
            object_field = SceneDistanceField(obj, opt.voxel_size_m, opt.surface_tolerance_m)
        except GridTooLargeError as exc:
            raise MapperInputError("object_cloud_m", str(exc)) from exc
        off = contacts_off_object(p, obj, plane, opt.object_contact_tolerance_m)
        if off.any():
            i = _first_bad(off)
            raise MapperInputError(
                f"cgrs[{i}].contact_point_m",
                f"{np.round(p[i], 4).tolist()} lies farther than "
                f"{opt.object_contact_tolerance_m * 100:g} cm from the object's points"
                + (" and the column under them down to the table" if plane is not None else
                   " (with a table, the column under them counts too)")
                + f"; {int(off.sum())} of {len(p)} contacts do: same frame and units as the "
                f"object cloud?")
    T_w_pcf = world_pcf(p, va, vb, w)
    radii = hand.sphere_radius_m.astype(np.float32)
    ranges = hand.width_ranges_m
    n_depth = depths.size

    parts: list[tuple[np.ndarray, ...]] = []
    generated = rejected_cons = rejected_coll = 0
    for t in range(len(type_names)):
        in_range = (w >= ranges[t, 0]) & (w <= ranges[t, 1] - opt.opening_margin_m)
        generated += int(in_range.sum()) * n_depth
        keep = in_range & cgr_ok & allowed[t]
        rejected_cons += int((in_range & ~keep).sum()) * n_depth
        idx = np.flatnonzero(keep)
        if idx.size == 0:
            continue
        q, T_b_pcf = hand.lookup(np.full(idx.size, t), w[idx])
        T_w_b0 = T_w_pcf[idx] @ _invert_rigid(T_b_pcf)  # [n, 4, 4] at depth 0
        shift = depths[None, :, None] * va[idx][:, None, :]  # [n, D, 3] (+d along v_a)
        w_open = np.minimum(w[idx] + opt.preshape_extra_width_m, ranges[t, 1])
        q_open, _ = hand.lookup(np.full(idx.size, t), w_open)
        depth = np.broadcast_to(depths, (idx.size, n_depth))  # [n, D] per candidate
        # World sphere centres at depth 0 of the closed grasp and of the open preshape (in
        # which the hand arrives): both must clear the table and the scene at the grasp pose.
        spheres_w0 = []
        if field_ is not None or check_table:
            R = T_w_b0[:, :3, :3].astype(np.float32)
            for width in (w[idx], w_open):
                c_base = hand.lookup_spheres(np.full(idx.size, t), width)  # [n, S, 3]
                spheres_w0.append(np.matmul(c_base, np.swapaxes(R, 1, 2))
                                  + T_w_b0[:, None, :3, 3].astype(np.float32))
        if check_table and opt.table_skim_clearance_m is not None:
            depth = np.concatenate([depth, _table_skim_depth(
                spheres_w0, radii, va[idx], plane, depths,
                opt.table_margin_m + opt.table_skim_clearance_m)[:, None]], axis=1)
            shift = np.nan_to_num(depth)[:, :, None] * va[idx][:, None, :]
        n_col = depth.shape[1]
        ok = np.isfinite(depth)
        if spheres_w0:
            # The closed grasp touches the object by design, hence the margin; the open hand
            # must touch nothing.
            for c0, margin in zip(spheres_w0, (opt.collision_margin_m, 0.0), strict=True):
                if check_table:
                    h0 = c0 @ plane[:3].astype(np.float32) + np.float32(plane[3])  # [n, S]
                    dh = shift @ plane[:3]  # [n, D]
                    lowest = (h0 - radii)[:, None, :] + dh[:, :, None].astype(np.float32)
                    ok &= (lowest >= -opt.table_margin_m).all(axis=2)
                if field_ is not None:
                    alive_i, alive_d = np.nonzero(ok)
                    hit = field_.collides(
                        c0[alive_i],
                        shift[alive_i, alive_d].astype(np.float32),
                        radii - np.float32(margin),
                    )
                    ok[alive_i[hit], alive_d[hit]] = False
        if object_field is not None:
            # Both raised contacts of a shallower grasp must still touch the object.
            c1 = p[idx][:, None, :] + shift  # [n, D, 3]
            c2 = c1 + (w[idx, None] * vb[idx])[:, None, :]
            on_surface = (object_field.distance(c1.astype(np.float32))
                          < opt.surface_tolerance_m) & (
                object_field.distance(c2.astype(np.float32)) < opt.surface_tolerance_m)
            # Deeper offsets are the paper's: power grasps wrap the object and their contacts
            # legitimately leave p_c's surface patch. Only the shallower ones are checked.
            ok &= on_surface | (depth >= 0)
        if opt.table_skim_fallback_only and n_col > n_depth:
            # Only where no fixed depth of the row survived: the object is too low for them.
            served = ok[:, :n_depth].any(axis=1)
            ok[served, n_depth:] = False
            depth[served, n_depth:] = np.nan
        skim = np.isfinite(depth[:, n_depth:]).sum()  # extra candidates: counted as generated
        generated += int(skim)
        rejected_coll += int((~ok).sum()) - (int(ok[:, n_depth:].size) - int(skim))
        ci, di = np.nonzero(ok)
        T = np.repeat(T_w_b0[:, None], n_col, axis=1)
        T[:, :, :3, 3] += shift
        parts.append((idx[ci], np.full(ci.size, t), depth[ci, di], T[ci, di], q[ci],
                      q_open[ci]))

    if parts:
        cgr_i, type_i, depth_m, T_sel, q_sel, q_open_sel = (
            np.concatenate(a) for a in zip(*parts, strict=True))
    else:
        cgr_i = type_i = np.zeros(0, dtype=np.int64)
        depth_m = np.zeros(0)
        T_sel = np.zeros((0, 4, 4))
        q_sel = np.zeros((0, len(hand.joint_names)))
        q_open_sel = q_sel.copy()
    score = prob[cgr_i]
    # Sort by score desc; among equal scores the deeper grasp first (more finger overlap with
    # the object, contacts further from its rim), then CGR index, width room and type.
    # Between grasp types for the same CGR, prefer the one with the most room around the width
    # (fingers that can both open past the object and squeeze further hold more reliably).
    room = np.minimum(w[cgr_i] - ranges[type_i, 0], ranges[type_i, 1] - w[cgr_i]) if len(
        cgr_i) else np.zeros(0)
    # Shallower grasps (negative depth) are a fallback for objects too low for the regular
    # depths: they rank after every regular-depth candidate.
    order = np.lexsort((type_i, -np.round(room, 3), cgr_i, -depth_m, -score, depth_m < 0))
    truncated = 0
    if cons.max_candidates is not None and order.size > cons.max_candidates:
        truncated = order.size - cons.max_candidates
        order = order[: cons.max_candidates]
    T_sel = T_sel[order]
    T_pre = T_sel.copy()
    T_pre[:, :3, 3] -= opt.pregrasp_offset_m * va[cgr_i[order]]  # back along -v_a
    return MappedGrasps(
        hand=hand.name,
        joint_names=list(hand.joint_names),
        grasp_type_names=list(type_names),
        cgr_index=cgr_i[order].astype(np.int64),
        grasp_type_index=type_i[order].astype(np.int64),
        depth_m=depth_m[order],
        T_world_base=T_sel,
        T_world_pregrasp=T_pre,
        q_full=q_sel[order],
        q_preshape=q_open_sel[order],
        score=score[order],
        generated=generated,
        rejected_constraints=rejected_cons,
        rejected_collision=rejected_coll,
        truncated=truncated,
    )
