"""Hand spec format (YAML) as dataclasses, with validation against the hand's URDF.

A hand is a URDF plus a spec. The spec names the hand base frame, the actuated joints, the
mimic couplings (``q_full = A q_act + b``; pytorch-kinematics ignores ``<mimic>``, so the
spec is the single source of truth for couplings), and the grasp types with their contact
points. Every error names the offending field, e.g.
``spec.couplings[2].leader: joint 'foo' not in URDF``.

Frame conventions (shared by every hand):
  * Positions in metres, angles in radians.
  * ``approach_axis`` is a unit vector in the hand base frame pointing from the palm out toward
    the object. The PCF (palm contact frame) built from the contact points has
    x = closing direction (side A -> side B), z = approach (``approach_axis`` made orthogonal
    to x), y = z x x, origin = midpoint between the two contact sides' surface centroids.
    ``bT_pcf`` maps PCF coordinates into the hand base frame.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from services.taxonomy import FEIX


class HandSpecError(ValueError):
    """Raised when a hand URDF or spec is invalid; the message starts with the field path."""


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    joint_type: str
    parent: str
    child: str
    lower: float
    upper: float


@dataclass(frozen=True)
class CollisionPrimitive:
    """A URDF collision element: ``kind`` is 'box' (size = full extents) or 'capsule'
    (size = (radius, cylinder length) along local z), posed by ``T_link_geom``."""

    link: str
    kind: str
    size: tuple[float, ...]
    T_link_geom: np.ndarray


@dataclass(frozen=True)
class UrdfInfo:
    links: list[str]
    joints: dict[str, UrdfJoint]
    collisions: list[CollisionPrimitive]


@dataclass(frozen=True)
class Coupling:
    follower: str
    leader: str
    ratio: float
    offset: float


@dataclass(frozen=True)
class ContactPoint:
    """A predefined contact P_c: ``xyz_m`` in ``link`` frame is the centre of the local pad
    curvature (a point on the pad surface when ``radius_m`` is 0, the capsule axis point of a
    fingertip otherwise); ``normal`` (link frame) is the direction the pad faces."""

    link: str
    xyz_m: tuple[float, float, float]
    radius_m: float
    normal: tuple[float, float, float]


@dataclass(frozen=True)
class LinearEquality:
    """Taxonomy constraint sum_i coeffs[i] * q[joints[i]] = value over actuated joints."""

    joints: tuple[str, ...]
    coeffs: tuple[float, ...]
    value: float


@dataclass(frozen=True)
class GraspTypeSpec:
    name: str
    feix_id: int
    width_min_m: float
    width_max_m: float
    open_config: dict[str, float]
    init_config: dict[str, float]
    fixed_joints: tuple[str, ...]
    equalities: tuple[LinearEquality, ...]
    side_a: tuple[ContactPoint, ...]
    side_b: tuple[ContactPoint, ...]
    contact_links: tuple[str, ...]
    approach_axis: tuple[float, float, float] | None
    description: str = ""


@dataclass(frozen=True)
class CollisionSphere:
    link: str
    centre_m: tuple[float, float, float]
    radius_m: float


@dataclass(frozen=True)
class HandSpec:
    name: str
    description: str
    base_link: str
    frame_convention: str
    approach_axis: tuple[float, float, float]
    actuated_joints: tuple[str, ...]
    couplings: tuple[Coupling, ...]
    grasp_types: tuple[GraspTypeSpec, ...]
    collision_spheres: tuple[CollisionSphere, ...] | None
    surface_spacing_m: float = 0.005


# --------------------------------------------------------------------------- URDF parsing


# Bound on every collision size, radius and geometry offset: a hand fits in 1 m, and the
# surface samples and collision spheres derived from larger geometry exhaust memory.
MAX_GEOMETRY_M = 1.0
# Bound on revolute joint limits (two turns either way): no hand joint turns further, and the
# solver's finite differences and limit hinges lose all precision on limits like 1e300.
MAX_REVOLUTE_RAD = 4 * np.pi
# Round-off allowed when a spec configuration sits on a joint limit (e.g. a limit written
# with fewer digits than the value).
LIMIT_TOL = 1e-9


def _floats(text: str | None, n: int, where: str) -> tuple[float, ...]:
    if text is None:
        return (0.0,) * n
    try:
        vals = tuple(float(v) for v in text.split())
    except ValueError as exc:
        raise HandSpecError(f"{where}: expected {n} numbers, got {text!r}") from exc
    if len(vals) != n:
        raise HandSpecError(f"{where}: expected {n} numbers, got {text!r}")
    if not all(np.isfinite(vals)):
        raise HandSpecError(f"{where}: expected {n} finite numbers, got {text!r}")
    return vals


def _attr_float(el: ET.Element, attr: str, where: str, default: str | None = None) -> float:
    """A finite float attribute; a missing one is ``default`` or an error."""
    text = el.get(attr, default)
    if text is None:
        raise HandSpecError(f"{where}.{attr}: required")
    try:
        val = float(text)
    except ValueError as exc:
        raise HandSpecError(f"{where}.{attr}: expected a number, got {text!r}") from exc
    if not np.isfinite(val):
        raise HandSpecError(f"{where}.{attr}: must be finite, got {text!r}")
    return val


def _size(val: float, where: str, allow_zero: bool = False) -> float:
    if val < 0 or (val == 0 and not allow_zero):
        raise HandSpecError(f"{where}: must be {'>=' if allow_zero else '>'} 0, got {val}")
    if val > MAX_GEOMETRY_M:
        raise HandSpecError(f"{where}: {val} m exceeds the {MAX_GEOMETRY_M} m bound on hand size")
    return val


def rpy_to_matrix(rpy: tuple[float, ...]) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _link_names(root: ET.Element) -> list[str]:
    links: list[str] = []
    for i, lk in enumerate(root.findall("link")):
        name = lk.get("name", "")
        if not name:
            raise HandSpecError(f"urdf: link #{i} has no name")
        if name in links:
            raise HandSpecError(f"urdf: duplicate link name '{name}'")
        links.append(name)
    return links


def _parse_joint(j: ET.Element, index: int, links: list[str]) -> UrdfJoint:
    name = j.get("name", "")
    if not name:
        raise HandSpecError(f"urdf: joint #{index} has no name")
    where = f"urdf: joint '{name}'"
    jtype = j.get("type", "")
    lo, hi = -np.inf, np.inf
    if jtype in ("revolute", "prismatic"):
        limit = j.find("limit")
        if limit is None:
            raise HandSpecError(f"urdf.joint[{name}].limit: required for {jtype} joints")
        lo = _attr_float(limit, "lower", f"urdf.joint[{name}].limit")
        hi = _attr_float(limit, "upper", f"urdf.joint[{name}].limit")
        if lo > hi:
            raise HandSpecError(f"urdf.joint[{name}].limit: invalid [{lo}, {hi}]")
        bound, unit = (MAX_REVOLUTE_RAD, "rad") if jtype == "revolute" else (MAX_GEOMETRY_M, "m")
        for attr, val in (("lower", lo), ("upper", hi)):
            if abs(val) > bound:
                raise HandSpecError(
                    f"urdf.joint[{name}].limit.{attr}: {val} {unit} exceeds the {jtype} joint "
                    f"bound |limit| <= {bound:.4g} {unit}"
                )
    limit = j.find("limit")
    if limit is not None:  # pytorch-kinematics parses these too
        for attr in ("effort", "velocity"):
            if limit.get(attr) is not None:
                _attr_float(limit, attr, f"urdf.joint[{name}].limit")
    origin = j.find("origin")
    if origin is not None:
        _floats(origin.get("xyz"), 3, f"urdf.joint[{name}].origin.xyz")
        _floats(origin.get("rpy"), 3, f"urdf.joint[{name}].origin.rpy")
    axis = j.find("axis")
    if axis is not None and axis.get("xyz") is not None:
        xyz = _floats(axis.get("xyz"), 3, f"urdf.joint[{name}].axis.xyz")
        if not np.linalg.norm(xyz) > 1e-9:
            raise HandSpecError(f"urdf.joint[{name}].axis.xyz: must be a non-zero vector")
    ends = {}
    for tag in ("parent", "child"):
        el = j.find(tag)
        if el is None:
            raise HandSpecError(f"urdf.joint[{name}]: needs <parent> and <child>")
        link = el.get("link", "")
        if link not in links:
            raise HandSpecError(f"{where} {tag} link '{link}' does not exist")
        ends[tag] = link
    return UrdfJoint(name, jtype, ends["parent"], ends["child"], lo, hi)


def _check_tree(links: list[str], joints: dict[str, UrdfJoint]) -> None:
    """The links must form one tree: pytorch-kinematics recurses forever on a cycle and
    silently drops (or roots the chain at) a second root."""
    parent_joint: dict[str, str] = {}
    children: dict[str, list[str]] = {lk: [] for lk in links}
    for j in joints.values():
        if j.child in parent_joint:
            raise HandSpecError(
                f"urdf: link '{j.child}' is the child of both joints '{parent_joint[j.child]}' "
                f"and '{j.name}'"
            )
        parent_joint[j.child] = j.name
        children[j.parent].append(j.child)
    roots = [lk for lk in links if lk not in parent_joint]
    if len(roots) != 1:
        found = f"found {roots}" if roots else "found none (kinematic cycle)"
        raise HandSpecError(
            f"urdf: need exactly one root link (a link that is no joint's child), {found}"
        )
    seen, stack = {roots[0]}, [roots[0]]
    while stack:
        for c in children[stack.pop()]:
            if c not in seen:
                seen.add(c)
                stack.append(c)
    cyclic = [lk for lk in links if lk not in seen]
    if cyclic:
        raise HandSpecError(f"urdf: kinematic cycle through links {cyclic}")


def _parse_collision(col: ET.Element, lname: str, where: str) -> CollisionPrimitive:
    origin = col.find("origin")
    xyz = _floats(origin.get("xyz") if origin is not None else None, 3, where + ".xyz")
    rpy = _floats(origin.get("rpy") if origin is not None else None, 3, where + ".rpy")
    if np.linalg.norm(xyz) > MAX_GEOMETRY_M:
        raise HandSpecError(f"{where}.xyz: offset exceeds the {MAX_GEOMETRY_M} m bound")
    T = np.eye(4)
    T[:3, :3] = rpy_to_matrix(rpy)
    T[:3, 3] = xyz
    geom = col.find("geometry")
    if geom is None or len(geom) == 0:
        raise HandSpecError(f"{where}.geometry: missing")
    g = geom[0]
    if g.tag == "box":
        size = _floats(g.get("size"), 3, where + ".box.size")
        for k, v in enumerate(size):
            _size(v, f"{where}.box.size[{k}]")
        return CollisionPrimitive(lname, "box", size, T)
    if g.tag == "capsule":
        r = _size(_attr_float(g, "radius", where + ".capsule"), where + ".capsule.radius")
        length = _attr_float(g, "length", where + ".capsule")
        _size(length, where + ".capsule.length", allow_zero=True)
        return CollisionPrimitive(lname, "capsule", (r, length), T)
    if g.tag == "sphere":
        r = _size(_attr_float(g, "radius", where + ".sphere"), where + ".sphere.radius")
        return CollisionPrimitive(lname, "capsule", (r, 0.0), T)
    raise HandSpecError(
        f"{where}.geometry: only box, capsule and sphere are supported (got <{g.tag}>)"
    )


def parse_urdf(urdf_text: str) -> UrdfInfo:
    """Parse and validate links, joints (with limits) and box/capsule collision primitives,
    before anything else (pytorch-kinematics, the geometry) sees the URDF."""
    try:
        root = ET.fromstring(urdf_text.encode())
    except ET.ParseError as exc:
        raise HandSpecError(f"urdf: not valid XML ({exc})") from exc
    if root.tag != "robot":
        raise HandSpecError("urdf: root element must be <robot>")
    links = _link_names(root)
    joints: dict[str, UrdfJoint] = {}
    for i, j in enumerate(root.findall("joint")):
        joint = _parse_joint(j, i, links)
        if joint.name in joints:
            raise HandSpecError(f"urdf: duplicate joint name '{joint.name}'")
        joints[joint.name] = joint
    if links:
        _check_tree(links, joints)
    collisions = [
        _parse_collision(col, lk.get("name", ""), f"urdf.link[{lk.get('name', '')}].collision[{i}]")
        for lk in root.findall("link")
        for i, col in enumerate(lk.findall("collision"))
    ]
    return UrdfInfo(links, joints, collisions)


# --------------------------------------------------------------------------- spec parsing


# Known keys per spec mapping: an unknown key is refused so that a typo (``contstraints``)
# cannot silently drop what it was meant to set.
SPEC_KEYS = frozenset({
    "name", "description", "base_link", "frame_convention", "approach_axis", "actuated_joints",
    "couplings", "grasp_types", "collision_spheres", "surface_spacing_m",
})
COUPLING_KEYS = frozenset({"follower", "leader", "ratio", "offset"})
GRASP_TYPE_KEYS = frozenset({
    "name", "feix_id", "description", "width_range_m", "open_config", "init_config",
    "constraints", "contact_points", "contact_links", "approach_axis",
})
CONSTRAINT_KEYS = frozenset({"fixed", "equal"})
EQUALITY_KEYS = frozenset({"joints", "coeffs", "value"})
CONTACT_SIDES_KEYS = frozenset({"side_a", "side_b"})
CONTACT_KEYS = frozenset({"link", "xyz_m", "radius_m", "normal"})
SPHERE_KEYS = frozenset({"link", "centre_m", "radius_m"})

# Widest grasp a hand may declare: the tables hold one row per millimetre of every type's
# range, and no hand this system drives opens wider than half a metre.
MAX_WIDTH_M = 0.5
# Narrowest width range: the mapper accepts a width w for [min, max] only when
# w <= max - opening_margin_m (MapperOptions.opening_margin_m, 0.01 m), so a narrower range
# could never be used. Kept here (not imported) so hands do not depend on the mapper.
MIN_WIDTH_SPAN_M = 0.01
FEIX_IDS = frozenset({0, *FEIX})  # 0 = a hand-specific type outside the taxonomy


def _keys(d: dict, known: frozenset[str], where: str) -> None:
    unknown = sorted(str(k) for k in d if k not in known)
    if unknown:
        raise HandSpecError(f"{where}: unknown key(s) {unknown} (known: {sorted(known)})")


def _mapping(v: Any, where: str, known: frozenset[str] | None = None) -> dict:
    if not isinstance(v, dict):
        raise HandSpecError(f"{where}: expected a mapping, got {type(v).__name__}")
    if known is not None:
        _keys(v, known, where)
    return v


def _list(v: Any, where: str) -> list:
    """A list; a missing or null value is an empty one."""
    if v is None:
        return []
    if not isinstance(v, list):
        raise HandSpecError(f"{where}: expected a list, got {type(v).__name__}")
    return v


def _name(v: Any, where: str) -> str:
    # YAML turns ``name: 12`` into an int (kept as "12"); null, lists, mappings and booleans
    # are never meant as a name ("None", "['a']", "True").
    if isinstance(v, bool) or not isinstance(v, (str, int)):
        raise HandSpecError(f"{where}: expected a string, got {v!r}")
    text = str(v)
    if not text:
        raise HandSpecError(f"{where}: must not be empty")
    return text


def _feix_id(v: Any, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v not in FEIX_IDS:
        raise HandSpecError(
            f"{where}: expected an integer Feix taxonomy number in [1, {max(FEIX)}] "
            f"(or 0 for a hand-specific type), got {v!r}"
        )
    return v


def _req(d: Any, key: str, where: str) -> Any:
    if not isinstance(d, dict):
        raise HandSpecError(f"{where}: expected a mapping")
    if key not in d:
        raise HandSpecError(f"{where}.{key}: required")
    return d[key]


def _vec3(v: Any, where: str, unit: bool = False) -> tuple[float, float, float]:
    try:
        arr = np.asarray(v, dtype=float)
    except (TypeError, ValueError) as exc:
        raise HandSpecError(f"{where}: expected 3 numbers") from exc
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise HandSpecError(f"{where}: expected 3 finite numbers, got {v!r}")
    if unit:
        n = float(np.linalg.norm(arr))
        if n < 1e-9:
            raise HandSpecError(f"{where}: must be a non-zero vector")
        arr = arr / n
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def _float(v: Any, where: str) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError) as exc:
        raise HandSpecError(f"{where}: expected a number, got {v!r}") from exc
    if not np.isfinite(f):
        raise HandSpecError(f"{where}: must be finite")
    return f


def _within_limits(val: float, joint: UrdfJoint) -> bool:
    return joint.lower - LIMIT_TOL <= val <= joint.upper + LIMIT_TOL


def _joint_map(
    d: Any, where: str, urdf: UrdfInfo, actuated: tuple[str, ...], couplings: tuple[Coupling, ...]
) -> dict[str, float]:
    """A joint -> value configuration over actuated joints, inside the joint limits (and so are
    the followers it drives): the solver clamps to the limits, so a value outside them would be
    silently replaced."""
    if d is None:
        return {}
    if not isinstance(d, dict):
        raise HandSpecError(f"{where}: expected a mapping joint -> value")
    out = {}
    for k, v in d.items():
        if k not in actuated:
            raise HandSpecError(f"{where}.{k}: not an actuated joint")
        val = _float(v, f"{where}.{k}")
        joint = urdf.joints[str(k)]
        if not _within_limits(val, joint):
            raise HandSpecError(
                f"{where}.{k}: {val} outside joint '{k}' limits [{joint.lower}, {joint.upper}]"
            )
        for c in couplings:
            fol = urdf.joints[c.follower]
            if c.leader == k and not _within_limits(c.ratio * val + c.offset, fol):
                raise HandSpecError(
                    f"{where}.{k}: {val} puts follower joint '{c.follower}' at "
                    f"{c.ratio * val + c.offset}, outside its limits [{fol.lower}, {fol.upper}]"
                )
        out[str(k)] = val
    return out


def _linked_item(item: Any, where: str, keys: frozenset[str], links: set[str]) -> str:
    """Checks a spec entry that belongs to a URDF link (a mapping of known keys with a
    ``link``) and returns that link's name."""
    _mapping(item, where, keys)
    link = str(_req(item, "link", where))
    if link not in links:
        raise HandSpecError(f"{where}.link: link '{link}' not in URDF")
    return link


def _contacts(items: Any, where: str, links: set[str]) -> tuple[ContactPoint, ...]:
    if not isinstance(items, list) or not items:
        raise HandSpecError(f"{where}: expected a non-empty list of contact points")
    out = []
    for i, c in enumerate(items):
        w = f"{where}[{i}]"
        link = _linked_item(c, w, CONTACT_KEYS, links)
        radius = _float(c.get("radius_m", 0.0), w + ".radius_m")
        if radius < 0:
            raise HandSpecError(f"{w}.radius_m: must be >= 0")
        out.append(
            ContactPoint(
                link,
                _vec3(_req(c, "xyz_m", w), w + ".xyz_m"),
                radius,
                _vec3(_req(c, "normal", w), w + ".normal", unit=True),
            )
        )
    return tuple(out)


def parse_spec(spec_text: str, urdf: UrdfInfo) -> HandSpec:
    """Parse and validate a YAML spec against the parsed URDF."""
    try:
        raw = yaml.safe_load(spec_text)
    except yaml.YAMLError as exc:
        raise HandSpecError(f"spec: not valid YAML ({exc})") from exc
    if not isinstance(raw, dict):
        raise HandSpecError("spec: top level must be a mapping")
    _keys(raw, SPEC_KEYS, "spec")
    links = set(urdf.links)
    movable = {n for n, j in urdf.joints.items() if j.joint_type in ("revolute", "prismatic")}
    for n, j in urdf.joints.items():
        if j.joint_type not in ("revolute", "prismatic", "fixed"):
            raise HandSpecError(f"urdf.joint[{n}].type: '{j.joint_type}' unsupported")

    name = _name(_req(raw, "name", "spec"), "spec.name")
    base_link = str(_req(raw, "base_link", "spec"))
    if base_link not in links:
        raise HandSpecError(f"spec.base_link: link '{base_link}' not in URDF")
    _check_base_is_rigid(base_link, urdf)
    approach = _vec3(_req(raw, "approach_axis", "spec"), "spec.approach_axis", unit=True)

    actuated_raw = _req(raw, "actuated_joints", "spec")
    if not isinstance(actuated_raw, list) or not actuated_raw:
        raise HandSpecError("spec.actuated_joints: expected a non-empty list")
    actuated = tuple(str(a) for a in actuated_raw)
    for i, a in enumerate(actuated):
        if a not in urdf.joints:
            raise HandSpecError(f"spec.actuated_joints[{i}]: joint '{a}' not in URDF")
        if a not in movable:
            raise HandSpecError(f"spec.actuated_joints[{i}]: joint '{a}' is fixed")
    if len(set(actuated)) != len(actuated):
        raise HandSpecError("spec.actuated_joints: duplicate joint names")

    couplings = _couplings(raw.get("couplings"), urdf, actuated, movable)
    types_raw = _req(raw, "grasp_types", "spec")
    if not isinstance(types_raw, list) or not types_raw:
        raise HandSpecError("spec.grasp_types: expected a non-empty list")
    grasp_types = []
    seen: set[str] = set()
    for i, t in enumerate(types_raw):
        gt = _grasp_type(t, f"spec.grasp_types[{i}]", urdf, actuated, couplings)
        if gt.name in seen:
            raise HandSpecError(f"spec.grasp_types[{i}].name: duplicate grasp type '{gt.name}'")
        seen.add(gt.name)
        grasp_types.append(gt)

    spacing = _float(raw.get("surface_spacing_m", 0.005), "spec.surface_spacing_m")
    if not 0.001 <= spacing <= 0.05:
        raise HandSpecError("spec.surface_spacing_m: must lie in [0.001, 0.05]")
    return HandSpec(
        name=name,
        description=str(raw.get("description", "")),
        base_link=base_link,
        frame_convention=str(raw.get("frame_convention", "")),
        approach_axis=approach,
        actuated_joints=actuated,
        couplings=couplings,
        grasp_types=tuple(grasp_types),
        collision_spheres=_spheres(raw.get("collision_spheres"), links),
        surface_spacing_m=spacing,
    )


def _check_base_is_rigid(base_link: str, urdf: UrdfInfo) -> None:
    """The base must be the URDF root or hang from it by fixed joints only: the kinematics
    re-expresses poses in the base frame with the base pose at q = 0, which is right only if
    no joint moves the base."""
    parent_joint = {j.child: j for j in urdf.joints.values()}
    link = base_link
    while link in parent_joint:  # parse_urdf checked the links form one tree
        j = parent_joint[link]
        if j.joint_type != "fixed":
            raise HandSpecError(
                f"spec.base_link: link '{base_link}' moves with {j.joint_type} joint '{j.name}' "
                "relative to the URDF root; the base must be the root link or attached to it "
                "by fixed joints"
            )
        link = j.parent


def _couplings(
    items: Any, urdf: UrdfInfo, actuated: tuple[str, ...], movable: set[str]
) -> tuple[Coupling, ...]:
    couplings = []
    followers: set[str] = set()
    for i, c in enumerate(_list(items, "spec.couplings")):
        w = f"spec.couplings[{i}]"
        _mapping(c, w, COUPLING_KEYS)
        fol, lead = str(_req(c, "follower", w)), str(_req(c, "leader", w))
        for key, jn in (("follower", fol), ("leader", lead)):
            if jn not in urdf.joints:
                raise HandSpecError(f"{w}.{key}: joint '{jn}' not in URDF")
        if lead not in actuated:
            raise HandSpecError(f"{w}.leader: joint '{lead}' is not actuated")
        if fol in actuated or fol in followers:
            raise HandSpecError(f"{w}.follower: joint '{fol}' is already driven")
        if fol not in movable:
            raise HandSpecError(f"{w}.follower: joint '{fol}' is fixed")
        followers.add(fol)
        couplings.append(
            Coupling(
                fol,
                lead,
                _float(c.get("ratio", 1.0), w + ".ratio"),
                _float(c.get("offset", 0.0), w + ".offset"),
            )
        )
    undriven = sorted(movable - set(actuated) - followers)
    if undriven:
        raise HandSpecError(
            f"spec.couplings: joint '{undriven[0]}' is neither actuated nor coupled"
        )
    return tuple(couplings)


def _width_range(rng: Any, w: str) -> tuple[float, float]:
    if not isinstance(rng, list) or len(rng) != 2:
        raise HandSpecError(f"{w}.width_range_m: expected [min, max]")
    wmin = _float(rng[0], w + ".width_range_m[0]")
    wmax = _float(rng[1], w + ".width_range_m[1]")
    if not 0.0 <= wmin < wmax:
        raise HandSpecError(f"{w}.width_range_m: need 0 <= min < max, got {rng}")
    if wmax > MAX_WIDTH_M:
        raise HandSpecError(f"{w}.width_range_m: max {wmax} m exceeds {MAX_WIDTH_M} m")
    if wmax - wmin < MIN_WIDTH_SPAN_M:
        raise HandSpecError(
            f"{w}.width_range_m: {rng} spans less than {MIN_WIDTH_SPAN_M} m, the mapper's "
            "opening margin, so no grasp could use it"
        )
    return wmin, wmax


def _constraints(
    raw: Any, w: str, actuated: tuple[str, ...]
) -> tuple[tuple[str, ...], tuple[LinearEquality, ...]]:
    cons = _mapping({} if raw is None else raw, w + ".constraints", CONSTRAINT_KEYS)
    fixed = tuple(str(j) for j in _list(cons.get("fixed"), w + ".constraints.fixed"))
    for k, j in enumerate(fixed):
        if j not in actuated:
            raise HandSpecError(f"{w}.constraints.fixed[{k}]: '{j}' is not actuated")
    eqs = []
    for k, e in enumerate(_list(cons.get("equal"), w + ".constraints.equal")):
        we = f"{w}.constraints.equal[{k}]"
        _mapping(e, we, EQUALITY_KEYS)
        js = tuple(str(j) for j in _list(_req(e, "joints", we), we + ".joints"))
        coeffs = tuple(
            _float(c, we + ".coeffs") for c in _list(e.get("coeffs", [1.0, -1.0]), we + ".coeffs")
        )
        if len(js) != len(coeffs) or not js:
            raise HandSpecError(f"{we}: joints and coeffs must have equal length")
        for j in js:
            if j not in actuated:
                raise HandSpecError(f"{we}.joints: '{j}' is not actuated")
        eqs.append(LinearEquality(js, coeffs, _float(e.get("value", 0.0), we + ".value")))
    return fixed, tuple(eqs)


def _grasp_type(
    t: Any, w: str, urdf: UrdfInfo, actuated: tuple[str, ...], couplings: tuple[Coupling, ...]
) -> GraspTypeSpec:
    _mapping(t, w, GRASP_TYPE_KEYS)
    links = set(urdf.links)
    tname = _name(_req(t, "name", w), w + ".name")
    wmin, wmax = _width_range(_req(t, "width_range_m", w), w)
    fixed, eqs = _constraints(t.get("constraints"), w, actuated)
    contacts = _mapping(_req(t, "contact_points", w), w + ".contact_points", CONTACT_SIDES_KEYS)
    side_a = _contacts(
        _req(contacts, "side_a", w + ".contact_points"), w + ".contact_points.side_a", links
    )
    side_b = _contacts(
        _req(contacts, "side_b", w + ".contact_points"), w + ".contact_points.side_b", links
    )
    clinks = tuple(str(lk) for lk in _list(t.get("contact_links"), w + ".contact_links"))
    for k, lk in enumerate(clinks):
        if lk not in links:
            raise HandSpecError(f"{w}.contact_links[{k}]: link '{lk}' not in URDF")
    missing = {c.link for c in side_a + side_b} - set(clinks)
    if missing:
        raise HandSpecError(
            f"{w}.contact_links: must include the contact point link '{sorted(missing)[0]}'"
        )
    t_app = t.get("approach_axis")
    joint_args = (urdf, actuated, couplings)
    return GraspTypeSpec(
        name=tname,
        feix_id=_feix_id(_req(t, "feix_id", w), w + ".feix_id"),
        width_min_m=wmin,
        width_max_m=wmax,
        open_config=_joint_map(t.get("open_config"), w + ".open_config", *joint_args),
        init_config=_joint_map(_req(t, "init_config", w), w + ".init_config", *joint_args),
        fixed_joints=fixed,
        equalities=eqs,
        side_a=side_a,
        side_b=side_b,
        contact_links=clinks,
        approach_axis=None if t_app is None else _vec3(t_app, w + ".approach_axis", True),
        description=str(t.get("description", "")),
    )


def _spheres(items: Any, links: set[str]) -> tuple[CollisionSphere, ...] | None:
    """Explicit collision spheres, or None to derive them from the URDF primitives."""
    if items is None:
        return None
    items = _list(items, "spec.collision_spheres")
    if not items:
        # An empty list would leave the hand without collision checking (and the mapper
        # without spheres to test); omit the key to derive them from the URDF instead.
        raise HandSpecError(
            "spec.collision_spheres: must not be empty (omit it to derive spheres from the URDF)"
        )
    out = []
    for i, s in enumerate(items):
        w = f"spec.collision_spheres[{i}]"
        lk = _linked_item(s, w, SPHERE_KEYS, links)
        r = _float(_req(s, "radius_m", w), w + ".radius_m")
        if not 0 < r <= MAX_GEOMETRY_M:
            raise HandSpecError(f"{w}.radius_m: must lie in (0, {MAX_GEOMETRY_M}]")
        out.append(CollisionSphere(lk, _vec3(_req(s, "centre_m", w), w + ".centre_m"), r))
    return tuple(out)
