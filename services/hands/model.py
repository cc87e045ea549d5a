"""HandModel: a loaded hand (URDF + spec + lookup tables) with vectorised queries.

Lookup tables (``tables.npz``, written by ``services.hands.tables.build_tables``) hold, per
grasp type tau and width w_l on a 1 mm grid, the joint configuration q*(w_l, tau) and the
PCF pose bT_pcf(w_l, tau). ``HandModel.lookup`` interpolates both linearly in width.

tables.npz keys (all plain arrays; load with ``allow_pickle=False``):
  format_version  int        table format, currently 1
  type_names      [T] str    grasp type names in spec order
  joint_names     [n] str    full joint order of ``q_full``
  grid_step_m     float      width grid step (0.001)
  grid_start_m    [T]        first grid width per type
  grid_count      [T] int    number of grid widths per type (rows beyond are padding)
  widths_m        [T, L]     grid widths (padding repeats the last width)
  q_full          [T, L, n]  solved full joint vectors (couplings applied)
  T_base_pcf      [T, L, 4, 4]  PCF pose in the hand base frame
  achieved_width_m [T, L]    J_w(q*) measured by FK on the solved configuration
  surface_xyz_link, surface_normal_link [P, 3], surface_link_index [P], surface_links [Ls]
                             surface samples (link frames) generated from collision primitives
  sphere_centre_link [S, 3], sphere_radius_m [S], sphere_link_index [S], sphere_links [Lc]
                             collision spheres (link frames)
  source_sha256   str        hash of URDF + spec text the table was built from
"""

from __future__ import annotations

import hashlib
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from services.hands.kinematics import (
    Kinematics,
    build_kinematics,
    coupling_matrix,
    joint_limits,
    spheres_from_primitives,
    surface_samples,
    transform_points,
)
from services.hands.spec import (
    GraspTypeSpec,
    HandSpec,
    HandSpecError,
    UrdfInfo,
    parse_spec,
    parse_urdf,
)

TABLE_FORMAT_VERSION = 1
GRID_STEP_M = 0.001
# Geometry budgets (built-in hands use < 4k samples, < 100 spheres): the mapper tests every
# sample and sphere per candidate, and the sphere table is [types, widths, spheres, 3].
MAX_SURFACE_SAMPLES = 100_000
MAX_COLLISION_SPHERES = 2_000
# Opposing pads meet at an obtuse angle; the tolerance refuses right angles (dot product 0)
# consistently whatever their round-off.
PAD_OPPOSITION_TOL = 1e-9


@dataclass
class LookupTables:
    type_names: list[str]
    grid_step_m: float
    grid_start_m: np.ndarray  # [T]
    grid_count: np.ndarray  # [T]
    widths_m: np.ndarray  # [T, L]
    q_full: np.ndarray  # [T, L, n]
    T_base_pcf: np.ndarray  # [T, L, 4, 4]
    achieved_width_m: np.ndarray  # [T, L]
    source_sha256: str


def source_hash(urdf_text: str, spec_text: str) -> str:
    return hashlib.sha256((urdf_text + "\0" + spec_text).encode()).hexdigest()


def _orthonormalise(R: np.ndarray) -> np.ndarray:
    """Re-orthonormalise interpolated frames [..., 3, 3] keeping x exact, then z, y = z x x
    (x is the closing direction, the axis that matters most for the contacts)."""
    x = R[..., :, 0]
    x = x / np.linalg.norm(x, axis=-1, keepdims=True)
    z = R[..., :, 2] - np.sum(R[..., :, 2] * x, axis=-1, keepdims=True) * x
    z = z / np.linalg.norm(z, axis=-1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


PATCH_VOXEL_M = 0.02


@dataclass(frozen=True)
class SurfacePatches:
    """Surface samples grouped by patch: patch q owns points ``point_order[start[q]:start[q+1]]``
    of its link ``link[q]``; ``centre`` [Q, 3] (link frame) and ``radius_m`` [Q] bound them."""

    point_order: np.ndarray  # [P] surface-sample indices sorted by patch
    start: np.ndarray  # [Q + 1]
    centre: np.ndarray  # [Q, 3]
    radius_m: np.ndarray  # [Q]
    link: np.ndarray  # [Q] into geom_links (patches are sorted by link)
    link_patch_start: np.ndarray  # [L + 1]: link l owns patches link_patch_start[l:l+2]
    link_centre: np.ndarray  # [L, 3] bounding sphere of each link's samples (link frame)
    link_radius_m: np.ndarray  # [L] (0 for a link without samples)
    # Offsets for triangle-inequality culling: a point's distance from its patch centre, a
    # patch centre's distance from its link centre.
    point_offset_m: np.ndarray  # [P], aligned with point_order
    patch_offset_m: np.ndarray  # [Q]


@dataclass
class HandModel:
    name: str
    directory: Path
    urdf_text: str
    spec_text: str
    spec: HandSpec
    urdf: UrdfInfo
    kin: Kinematics
    joint_names: list[str]
    actuated_joint_names: list[str]
    A_full_act: np.ndarray  # [n, m]
    b_full: np.ndarray  # [n]
    q_lower: np.ndarray  # [n]
    q_upper: np.ndarray  # [n]
    geom_links: list[str]  # links that carry collision geometry
    sphere_centre_link: np.ndarray  # [S, 3]
    sphere_radius_m: np.ndarray  # [S]
    sphere_link_index: np.ndarray  # [S] into geom_links
    surface_xyz_link: np.ndarray  # [P, 3]
    surface_normal_link: np.ndarray  # [P, 3]
    surface_link_index: np.ndarray  # [P] into geom_links
    tables: LookupTables | None = None
    _sphere_table: np.ndarray | None = None  # [T, L, S, 3] base-frame centres, built lazily
    _patches: SurfacePatches | None = None  # built lazily by surface_patches()

    # ------------------------------------------------------------------ basic accessors
    @property
    def grasp_types(self) -> list[GraspTypeSpec]:
        return list(self.spec.grasp_types)

    @property
    def grasp_type_names(self) -> list[str]:
        return [t.name for t in self.spec.grasp_types]

    def grasp_type_index(self, name: str) -> int:
        names = self.grasp_type_names
        if name not in names:
            raise KeyError(f"hand '{self.name}' has no grasp type '{name}' (has {names})")
        return names.index(name)

    @property
    def width_ranges_m(self) -> np.ndarray:
        """[T, 2] (min, max) width per grasp type."""
        return np.array([[t.width_min_m, t.width_max_m] for t in self.spec.grasp_types])

    def expand(self, q_act: np.ndarray) -> np.ndarray:
        """q_full [N, n] = A q_act + b for actuated joints q_act [N, m]."""
        return np.asarray(q_act, dtype=float) @ self.A_full_act.T + self.b_full

    @property
    def q_lower_act(self) -> np.ndarray:
        return np.array([self.urdf.joints[j].lower for j in self.actuated_joint_names])

    @property
    def q_upper_act(self) -> np.ndarray:
        return np.array([self.urdf.joints[j].upper for j in self.actuated_joint_names])

    # ------------------------------------------------------------------ kinematics
    def link_poses(self, q_full: np.ndarray, links: list[str]) -> np.ndarray:
        """Link poses in the hand base frame, [N, L, 4, 4] for q_full [N, n]."""
        q = torch.as_tensor(np.atleast_2d(q_full), dtype=torch.float64)
        with torch.no_grad():
            return self.kin.link_poses(q, links).numpy()

    def collision_spheres_at(self, q_full: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Collision sphere centres in the base frame [N, S, 3] and radii [S]."""
        T = self.link_poses(q_full, self.geom_links)
        return transform_points(
            T, self.sphere_centre_link, self.sphere_link_index
        ), self.sphere_radius_m

    def surface_points_at(self, q_full: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Surface samples in the base frame: points [N, P, 3], normals [N, P, 3], link [P]."""
        T = self.link_poses(q_full, self.geom_links)
        pts = transform_points(T, self.surface_xyz_link, self.surface_link_index)
        nrm = transform_points(
            T, self.surface_normal_link, self.surface_link_index, rotate_only=True
        )
        return pts, nrm, self.surface_link_index

    def surface_patches(self) -> SurfacePatches:
        """The surface samples grouped into small patches (2 cm voxels of their link frame),
        each with a bounding sphere, so a proximity query can skip whole patches."""
        if self._patches is None:
            voxel = np.floor(self.surface_xyz_link / PATCH_VOXEL_M).astype(np.int64)
            key = np.concatenate([self.surface_link_index[:, None], voxel], axis=1)
            _, patch_of_point = np.unique(key, axis=0, return_inverse=True)
            patch_of_point = patch_of_point.reshape(-1)
            order = np.argsort(patch_of_point, kind="stable")
            sizes = np.bincount(patch_of_point)
            start = np.concatenate([[0], np.cumsum(sizes)])
            sums = np.zeros((len(sizes), 3))
            np.add.at(sums, patch_of_point, self.surface_xyz_link)
            centre = sums / sizes[:, None]
            radius = np.zeros(len(sizes))
            np.maximum.at(radius, patch_of_point,
                          np.linalg.norm(self.surface_xyz_link - centre[patch_of_point], axis=1))
            link = np.zeros(len(sizes), np.int64)
            link[patch_of_point] = self.surface_link_index
            L = len(self.geom_links)
            link_start = np.searchsorted(link, np.arange(L + 1))
            link_centre, link_radius = np.zeros((L, 3)), np.zeros(L)
            for i in np.unique(self.surface_link_index):
                xyz = self.surface_xyz_link[self.surface_link_index == i]
                link_centre[i] = xyz.mean(axis=0)
                link_radius[i] = np.linalg.norm(xyz - link_centre[i], axis=1).max()
            point_offset = np.linalg.norm(
                self.surface_xyz_link[order] - centre[patch_of_point[order]], axis=1)
            patch_offset = np.linalg.norm(centre - link_centre[link], axis=1)
            self._patches = SurfacePatches(order, start, centre, radius, link, link_start,
                                           link_centre, link_radius, point_offset, patch_offset)
        return self._patches

    # ------------------------------------------------------------------ lookup
    def _require_tables(self) -> LookupTables:
        if self.tables is None:
            raise RuntimeError(
                f"hand '{self.name}' has no lookup tables; run `python -m services.hands build "
                f"{self.name}`"
            )
        return self.tables

    def _grid_coords(
        self, type_index: np.ndarray, width_m: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        tb = self._require_tables()
        t = np.asarray(type_index, dtype=np.int64)
        w = np.asarray(width_m, dtype=float)
        if t.shape != w.shape:
            raise ValueError(f"type_index {t.shape} and width_m {w.shape} shapes differ")
        if t.size and (t.min() < 0 or t.max() >= len(tb.type_names)):
            raise IndexError(f"grasp type index out of range [0, {len(tb.type_names)})")
        count = tb.grid_count[t]
        f = np.clip((w - tb.grid_start_m[t]) / tb.grid_step_m, 0.0, count - 1.0)
        i0 = np.minimum(np.floor(f).astype(np.int64), np.maximum(count - 2, 0))
        i1 = np.minimum(i0 + 1, count - 1)
        a = np.clip(f - i0, 0.0, 1.0)
        return t, i0, i1, a

    def lookup(
        self, grasp_type_index: np.ndarray, width_m: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Interpolated (q_full [N, n], T_base_pcf [N, 4, 4]) for types [N] and widths [N].

        Widths outside a type's range are clamped to it (the mapper filters them first)."""
        tb = self._require_tables()
        t, i0, i1, a = self._grid_coords(grasp_type_index, width_m)
        a1 = a[:, None]
        q = (1 - a1) * tb.q_full[t, i0] + a1 * tb.q_full[t, i1]
        T = (1 - a1[..., None]) * tb.T_base_pcf[t, i0] + a1[..., None] * tb.T_base_pcf[t, i1]
        T[:, :3, :3] = _orthonormalise(T[:, :3, :3])
        T[:, 3] = (0.0, 0.0, 0.0, 1.0)
        return q, T

    def lookup_spheres(self, grasp_type_index: np.ndarray, width_m: np.ndarray) -> np.ndarray:
        """Collision sphere centres in the base frame [N, S, 3] at the looked-up q*(w, tau).

        Interpolates a table of FK'd centres (built once per model) instead of running FK per
        query: centres move by well under a millimetre per 1 mm width step, so linear
        interpolation is accurate to a small fraction of the collision margin."""
        tb = self._require_tables()
        if self._sphere_table is None:
            T_n, L_n, n = tb.q_full.shape
            centres, _ = self.collision_spheres_at(tb.q_full.reshape(T_n * L_n, n))
            self._sphere_table = centres.reshape(T_n, L_n, -1, 3).astype(np.float32)
        t, i0, i1, a = self._grid_coords(grasp_type_index, width_m)
        a3 = a.astype(np.float32)[:, None, None]
        return (1 - a3) * self._sphere_table[t, i0] + a3 * self._sphere_table[t, i1]


# ---------------------------------------------------------------------- loading


def _surface_sample_estimate(prims: list, spacing_m: float) -> float:
    """About how many surface samples ``surface_samples`` makes (checked before it allocates)."""
    total = 0.0
    for p in prims:
        if p.kind == "capsule":
            r, length = p.size
            total += (2 * np.pi * r * length + 4 * np.pi * r * r) / spacing_m**2 + 16
        else:
            ex, ey, ez = (np.asarray(p.size) / spacing_m) + 2
            total += 2 * (ex * ey + ey * ez + ex * ez)
    return total


def _geometry(spec: HandSpec, urdf: UrdfInfo) -> tuple[list[str], tuple[np.ndarray, ...]]:
    prims = list(urdf.collisions)
    estimate = _surface_sample_estimate(prims, spec.surface_spacing_m)
    if estimate > MAX_SURFACE_SAMPLES:
        raise HandSpecError(
            f"urdf: the collision geometry needs ~{int(estimate)} surface samples at "
            f"spec.surface_spacing_m = {spec.surface_spacing_m} (limit {MAX_SURFACE_SAMPLES}); "
            "raise surface_spacing_m or simplify the geometry"
        )
    links = sorted({p.link for p in prims}, key=urdf.links.index)
    spheres = (
        list(spec.collision_spheres)
        if spec.collision_spheres is not None
        else spheres_from_primitives(prims)
    )
    if len(spheres) > MAX_COLLISION_SPHERES:
        raise HandSpecError(
            f"urdf: the collision geometry needs {len(spheres)} collision spheres (limit "
            f"{MAX_COLLISION_SPHERES}); simplify it or list spec.collision_spheres"
        )
    links = links + sorted({s.link for s in spheres} - set(links), key=urdf.links.index)
    s_centre = np.array([s.centre_m for s in spheres], dtype=float).reshape(-1, 3)
    s_radius = np.array([s.radius_m for s in spheres], dtype=float)
    s_link = np.array([links.index(s.link) for s in spheres], dtype=np.int64)
    if not prims:
        raise HandSpecError("urdf: no collision geometry (box/capsule) on any link")
    xyz, nrm, idx = surface_samples(prims, links, spec.surface_spacing_m)
    return links, (s_centre, s_radius, s_link, xyz, nrm, idx)


def initial_config(model: HandModel, gt: GraspTypeSpec) -> np.ndarray:
    """A grasp type's starting actuated configuration: its ``init_config``, other joints at 0
    clipped to their limits."""
    q = np.clip(0.0, model.q_lower_act, model.q_upper_act)
    for j, v in gt.init_config.items():
        q[model.actuated_joint_names.index(j)] = v
    return q


def check_pads_oppose(model: HandModel) -> None:
    """Each grasp type's two sides must face each other at its initial configuration.

    The PCF closing direction is side A's mean pad normal minus side B's, and the solver only
    turns the pads from there, so sides facing the same way give no closing direction and a
    table without usable widths. The dot product of the two mean normals is frame-invariant,
    so the hand base frame serves as well as the grasp frame."""
    for i, gt in enumerate(model.spec.grasp_types):
        pads = gt.side_a + gt.side_b
        q_full = model.expand(initial_config(model, gt)[None])
        R = model.link_poses(q_full, [c.link for c in pads])[0, :, :3, :3]
        normals = np.einsum("kij,kj->ki", R, np.array([c.normal for c in pads]))
        k = len(gt.side_a)
        dot = float(normals[:k].mean(0) @ normals[k:].mean(0))
        if dot > -PAD_OPPOSITION_TOL:
            raise HandSpecError(
                f"spec.grasp_types[{i}].contact_points: the side_a and side_b pads of grasp type "
                f"'{gt.name}' do not face each other at its init_config (mean pad normals' dot "
                f"product {dot:+.3f}, need < 0), so it cannot pinch; flip one side's normals or "
                "change init_config"
            )


def load_tables(path: Path, model: HandModel) -> LookupTables | None:
    """Load tables.npz if present and built from this exact URDF + spec, else None.

    An unreadable file (truncated, not a zip, missing arrays) is a HandSpecError naming it."""
    if not path.exists():
        return None
    try:
        return _read_tables(path, model)
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        raise HandSpecError(
            f"{path.name}: unreadable in {path.parent} ({type(exc).__name__}: {exc}); rebuild "
            f"it with `python -m services.hands build {model.name}`"
        ) from exc


def _read_tables(path: Path, model: HandModel) -> LookupTables | None:
    with np.load(path, allow_pickle=False) as z:
        if int(z["format_version"]) != TABLE_FORMAT_VERSION:
            return None
        if str(z["source_sha256"]) != source_hash(model.urdf_text, model.spec_text):
            return None
        if list(z["joint_names"]) != model.joint_names:
            return None
        return LookupTables(
            type_names=[str(s) for s in z["type_names"]],
            grid_step_m=float(z["grid_step_m"]),
            grid_start_m=z["grid_start_m"].astype(float),
            grid_count=z["grid_count"].astype(np.int64),
            widths_m=z["widths_m"],
            q_full=z["q_full"],
            T_base_pcf=z["T_base_pcf"],
            achieved_width_m=z["achieved_width_m"],
            source_sha256=str(z["source_sha256"]),
        )


def load_hand_dir(directory: Path, with_tables: bool = True) -> HandModel:
    """Load ``hand.urdf`` + ``spec.yaml`` (+ ``tables.npz``) from a hand directory."""
    directory = Path(directory)
    urdf_path, spec_path = directory / "hand.urdf", directory / "spec.yaml"
    for p in (urdf_path, spec_path):
        if not p.exists():
            raise HandSpecError(f"{p.name}: not found in {directory}")
    return model_from_text(read_text(urdf_path), read_text(spec_path), directory, with_tables)


def read_text(path: Path) -> str:
    """A hand file's UTF-8 text; undecodable bytes are a HandSpecError naming the file."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise HandSpecError(f"{Path(path).name}: not UTF-8 text ({exc})") from exc


def model_from_text(
    urdf_text: str, spec_text: str, directory: Path, with_tables: bool = True
) -> HandModel:
    urdf = parse_urdf(urdf_text)
    spec = parse_spec(spec_text, urdf)
    try:
        kin = build_kinematics(urdf_text, spec.base_link)
    except Exception as exc:
        # parse_urdf validates what this package reads; pytorch-kinematics also parses
        # elements it ignores (inertials, visuals, dynamics), so its failures name the URDF.
        raise HandSpecError(f"urdf: pytorch-kinematics cannot build the chain ({exc})") from exc
    names = kin.joint_names
    A, b = coupling_matrix(spec, names)
    lo, hi = joint_limits(urdf, names)
    links, (s_c, s_r, s_l, xyz, nrm, idx) = _geometry(spec, urdf)
    model = HandModel(
        name=spec.name,
        directory=Path(directory),
        urdf_text=urdf_text,
        spec_text=spec_text,
        spec=spec,
        urdf=urdf,
        kin=kin,
        joint_names=names,
        actuated_joint_names=list(spec.actuated_joints),
        A_full_act=A,
        b_full=b,
        q_lower=lo,
        q_upper=hi,
        geom_links=links,
        sphere_centre_link=s_c,
        sphere_radius_m=s_r,
        sphere_link_index=s_l,
        surface_xyz_link=xyz,
        surface_normal_link=nrm,
        surface_link_index=idx,
    )
    check_pads_oppose(model)
    if with_tables:
        model.tables = load_tables(Path(directory) / "tables.npz", model)
    return model
