"""Object library: `pybullet_data/random_urdfs` and procedural functional objects with parts.

Identity is `ObjectSpec(kind, seed, split)`: `kind="random_urdf"` with `seed` = the NNN index, or
a procedural kind (`parts.PROCEDURAL_KINDS`) whose geometry is a pure function of (kind, seed).
A spec validates its seed against its split on construction (`splits.SplitError`), so an object
can never be asked for under the wrong split.

Procedural objects are exported once to a cache directory (`$ADAVLG_OBJECT_CACHE`, default
`~/.cache/adavlg/objects`) as a URDF: one link per named part (the first part is the base, the
others hang on fixed joints), each link with one visual OBJ and one convex OBJ per collision
piece, mass and inertia from the piece volumes, friction and colour. Because every part is its
own link, PyBullet's segmentation mask with `ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX` yields
body id and part (`part index = link index + 1`, the base being part 0).

Object frame: the base link frame. For procedural objects its origin is the base part's centre
of mass (so PyBullet's base pose — the base inertial frame — *is* the object frame) and its axes
are the upright geometry axes of `parts`. For random_urdfs it is the URDF link frame.
"""

from __future__ import annotations

import functools
import json
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zlib
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pybullet_data
import trimesh

from sim_harness import parts
from sim_harness.splits import (
    PROCEDURAL_SEED_RANGES,
    RANDOM_URDF_RANGES,
    SplitError,
    check_split,
    procedural_split,
    random_urdf_split,
)

RANDOM_URDF = "random_urdf"
KINDS: tuple[str, ...] = (RANDOM_URDF, *parts.PROCEDURAL_KINDS)
# pybullet_data ships random_urdfs/168/168.obj with every vertex NaN: no shape to grasp.
BROKEN_RANDOM_URDFS: frozenset[int] = frozenset({168})
# Bump when `parts` geometry changes so stale cache entries are never reused.
GEOMETRY_VERSION = 1
DEFAULT_LATERAL_FRICTION = 0.5
# Without some rolling resistance balls and cans lying on their side roll off the table.
ROLLING_FRICTION = 1e-3
SPINNING_FRICTION = 1e-3


@dataclass(frozen=True)
class ObjectSpec:
    """What object: `kind`, `seed` (random_urdf index or procedural seed), declared `split`.

    `mass_kg=None` keeps the asset's own mass (0.1 kg for random_urdfs, density-based for
    procedural objects); otherwise every link's mass and inertia are scaled to that total.
    """

    kind: str
    seed: int
    split: str
    mass_kg: float | None = None
    lateral_friction: float = DEFAULT_LATERAL_FRICTION

    def __post_init__(self) -> None:
        check_split(self.split)
        if self.kind not in KINDS:
            raise ValueError(f"unknown object kind {self.kind!r}; expected one of {KINDS}")
        if self.kind == RANDOM_URDF and self.seed in BROKEN_RANDOM_URDFS:
            raise ValueError(f"random_urdf {self.seed}: pybullet_data's mesh of it has only "
                             "NaN vertices (sim_harness.objects.BROKEN_RANDOM_URDFS)")
        owner = (
            random_urdf_split(self.seed)
            if self.kind == RANDOM_URDF
            else procedural_split(self.seed)
        )
        if owner != self.split:
            raise SplitError(
                f"{self.kind} seed {self.seed} belongs to split {owner!r}, not {self.split!r}"
            )
        if self.mass_kg is not None and not self.mass_kg > 0:
            raise ValueError(f"mass_kg must be positive, got {self.mass_kg}")

    @property
    def name(self) -> str:
        return (
            f"{self.kind}_{self.seed:03d}"
            if self.kind == RANDOM_URDF
            else f"{self.kind}_{self.seed}"
        )

    @property
    def procedural(self) -> bool:
        return self.kind != RANDOM_URDF

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ObjectSpec:
        return cls(**data)


@dataclass(frozen=True)
class ObjectAsset:
    """Files and ground truth of one object; meshes are in the object frame, metres."""

    spec: ObjectSpec
    urdf_path: Path
    part_names: tuple[str, ...]
    part_mesh_paths: tuple[Path, ...]  # visual mesh of each part
    mesh_scale: float
    mass_kg: float

    def labelled_mesh(self) -> tuple[trimesh.Trimesh, np.ndarray]:
        """The rendered surface and the part index of every vertex."""
        return _labelled_mesh(self.part_mesh_paths, self.mesh_scale)

    def mesh(self) -> trimesh.Trimesh:
        return self.labelled_mesh()[0]

    def vertex_part_index(self) -> np.ndarray:
        return self.labelled_mesh()[1]


@functools.lru_cache(maxsize=256)
def _labelled_mesh(paths: tuple[Path, ...], scale: float) -> tuple[trimesh.Trimesh, np.ndarray]:
    meshes = [trimesh.load(p, force="mesh", process=False) for p in paths]
    labels = np.concatenate(
        [np.full(len(m.vertices), i, dtype=np.int32) for i, m in enumerate(meshes)]
    )
    mesh = trimesh.util.concatenate(meshes)
    mesh.apply_scale(scale)
    labels.flags.writeable = False
    return mesh, labels


def object_cache_dir() -> Path:
    return Path(
        os.environ.get("ADAVLG_OBJECT_CACHE", Path.home() / ".cache" / "adavlg" / "objects")
    )


def object_rng(kind: str, seed: int) -> np.random.Generator:
    """Geometry randomness for one procedural object; independent across kinds for one seed."""
    return np.random.default_rng(np.random.SeedSequence([seed, zlib.crc32(kind.encode())]))


def build_asset(spec: ObjectSpec) -> ObjectAsset:
    """The asset for `spec`, exporting a procedural object to the cache on first use."""
    if spec.kind == RANDOM_URDF:
        return _random_urdf_asset(spec)
    directory = object_cache_dir() / f"{spec.kind}-{spec.seed}-g{GEOMETRY_VERSION}"
    if not (directory / "meta.json").exists():
        _export_procedural(spec, directory)
    meta = json.loads((directory / "meta.json").read_text())
    return ObjectAsset(
        spec=spec,
        urdf_path=directory / "object.urdf",
        part_names=tuple(meta["part_names"]),
        part_mesh_paths=tuple(directory / f"{name}.obj" for name in meta["part_names"]),
        mesh_scale=1.0,
        mass_kg=float(meta["mass_kg"]),
    )


def _random_urdf_asset(spec: ObjectSpec) -> ObjectAsset:
    urdf = (
        Path(pybullet_data.getDataPath())
        / "random_urdfs"
        / f"{spec.seed:03d}"
        / f"{spec.seed:03d}.urdf"
    )
    root = ET.parse(urdf).getroot()
    visual = root.find("link/visual")
    if visual is None:
        raise FileNotFoundError(f"{urdf} has no visual")
    origin = visual.find("origin")
    if origin is not None and any(
        float(v) != 0.0
        for v in (origin.get("xyz", "0 0 0") + " " + origin.get("rpy", "0 0 0")).split()
    ):
        raise ValueError(f"{urdf}: visual origin must be identity for the ground-truth mesh")
    mesh = visual.find("geometry/mesh")
    assert mesh is not None
    scale = {float(s) for s in mesh.get("scale", "1 1 1").split()}
    if len(scale) != 1:
        raise ValueError(f"{urdf}: non-uniform mesh scale")
    mass = root.find("link/inertial/mass")
    return ObjectAsset(
        spec=spec,
        urdf_path=urdf,
        part_names=("body",),
        part_mesh_paths=(urdf.parent / mesh.get("filename", ""),),
        mesh_scale=scale.pop(),
        mass_kg=float(mass.get("value", "0.1")) if mass is not None else 0.1,
    )


def _write_obj(path: Path, mesh: trimesh.Trimesh) -> None:
    # Our own writer: deterministic text (bit-identical caches) and no materials to resolve.
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces]
    path.write_text("\n".join(lines) + "\n")


def _fmt(values: Any) -> str:
    return " ".join(repr(float(v)) for v in np.atleast_1d(values))


def _export_procedural(spec: ObjectSpec, directory: Path) -> None:
    part_list = parts.BUILDERS[spec.kind](object_rng(spec.kind, spec.seed))
    part_meshes = [trimesh.util.concatenate(part.pieces) for part in part_list]
    props = [m.mass_properties for m in part_meshes]
    origin = props[0].center_mass  # object frame = base part centre of mass (see module doc)

    robot = ET.Element("robot", name=spec.name)
    meta_parts = []
    directory.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{spec.name}-", dir=directory.parent))
    total_mass = 0.0
    for index, (part, mesh, prop) in enumerate(zip(part_list, part_meshes, props, strict=True)):
        mass = float(prop.volume * part.density_kg_m3)
        total_mass += mass
        # Off-diagonal terms are dropped: PyBullet would otherwise rotate the base inertial
        # frame to principal axes, and the base pose would stop being the object frame.
        inertia = np.diag(prop.inertia) * part.density_kg_m3
        com = np.zeros(3) if index == 0 else prop.center_mass - origin
        link = ET.SubElement(robot, "link", name=part.name)
        contact = ET.SubElement(link, "contact")
        ET.SubElement(contact, "lateral_friction", value=repr(DEFAULT_LATERAL_FRICTION))
        ET.SubElement(contact, "rolling_friction", value=repr(ROLLING_FRICTION))
        ET.SubElement(contact, "spinning_friction", value=repr(SPINNING_FRICTION))
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz=_fmt(com), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=repr(mass))
        ixx, iyy, izz = (repr(float(v)) for v in inertia)
        ET.SubElement(inertial, "inertia", ixx=ixx, ixy="0", ixz="0", iyy=iyy, iyz="0", izz=izz)
        _write_obj(tmp / f"{part.name}.obj", mesh.copy().apply_translation(-origin))
        visual = ET.SubElement(link, "visual")
        ET.SubElement(ET.SubElement(visual, "geometry"), "mesh", filename=f"{part.name}.obj")
        material = ET.SubElement(visual, "material", name=f"{part.name}_colour")
        ET.SubElement(material, "color", rgba=_fmt(part.rgba))
        for k, piece in enumerate(part.pieces):
            filename = f"{part.name}_c{k:02d}.obj"
            _write_obj(tmp / filename, piece.copy().apply_translation(-origin))
            collision = ET.SubElement(link, "collision")
            ET.SubElement(ET.SubElement(collision, "geometry"), "mesh", filename=filename)
        if index > 0:
            joint = ET.SubElement(robot, "joint", name=f"{part.name}_fixed", type="fixed")
            ET.SubElement(joint, "parent", link=part_list[0].name)
            ET.SubElement(joint, "child", link=part.name)
            ET.SubElement(joint, "origin", xyz="0 0 0", rpy="0 0 0")
        meta_parts.append(
            {
                "name": part.name,
                "mass_kg": mass,
                "pieces": len(part.pieces),
                "rgba": list(part.rgba),
            }
        )
    ET.indent(robot)
    (tmp / "object.urdf").write_text(ET.tostring(robot, encoding="unicode") + "\n")
    meta = {
        "kind": spec.kind,
        "seed": spec.seed,
        "geometry_version": GEOMETRY_VERSION,
        "part_names": [p.name for p in part_list],
        "parts": meta_parts,
        "mass_kg": total_mass,
    }
    (tmp / "meta.json").write_text(json.dumps(meta, indent=2) + "\n")
    tmp.chmod(0o755)  # mkdtemp makes it private; a shared cache must stay readable
    try:
        tmp.rename(directory)  # atomic publish; concurrent builders produce identical files
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
        if not (directory / "meta.json").exists():
            raise


def objects_for_split(
    split: str,
    rng: np.random.Generator,
    n: int,
    *,
    kinds: tuple[str, ...] | None = None,
    procedural_fraction: float = 0.5,
) -> list[ObjectSpec]:
    """`n` object specs drawn only from `split`.

    Each object is procedural with probability `procedural_fraction` (kind uniform over the
    procedural entries of `kinds`), otherwise a random_urdf; `kinds` restricts both choices.
    Seeds are uniform over `splits.PROCEDURAL_SEED_RANGES` / `RANDOM_URDF_RANGES` (held-out
    procedural objects are drawn from 20000–29999, a subset of the held-out seeds ≥ 20000),
    never one of `BROKEN_RANDOM_URDFS`.
    """
    check_split(split)
    kinds = KINDS if kinds is None else kinds
    unknown = set(kinds) - set(KINDS)
    if unknown:
        raise ValueError(f"unknown kinds {sorted(unknown)}")
    procedural = [k for k in kinds if k != RANDOM_URDF]
    if not procedural:
        procedural_fraction = 0.0
    elif RANDOM_URDF not in kinds:
        procedural_fraction = 1.0
    specs = []
    for _ in range(n):
        if rng.random() < procedural_fraction:
            kind = procedural[int(rng.integers(len(procedural)))]
            start, stop = PROCEDURAL_SEED_RANGES[split]
        else:
            kind = RANDOM_URDF
            start, stop = RANDOM_URDF_RANGES[split]
        seed = int(rng.integers(start, stop))
        while kind == RANDOM_URDF and seed in BROKEN_RANDOM_URDFS:  # draws without it stay put
            seed = int(rng.integers(start, stop))
        specs.append(ObjectSpec(kind, seed, split))
    return specs
