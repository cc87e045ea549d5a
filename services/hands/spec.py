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


def _floats(text: str | None, n: int, where: str) -> tuple[float, ...]:
    if text is None:
        return (0.0,) * n
    try:
        vals = tuple(float(v) for v in text.split())
    except ValueError as exc:
        raise HandSpecError(f"{where}: expected {n} numbers, got {text!r}") from exc
    if len(vals) != n:
        raise HandSpecError(f"{where}: expected {n} numbers, got {text!r}")
    return vals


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


def parse_urdf(urdf_text: str) -> UrdfInfo:
    """Parse links, joints (with limits) and box/capsule collision primitives."""
    try:
        root = ET.fromstring(urdf_text.encode())
    except ET.ParseError as exc:
        raise HandSpecError(f"urdf: not valid XML ({exc})") from exc
    if root.tag != "robot":
        raise HandSpecError("urdf: root element must be <robot>")
    links = [lk.get("name", "") for lk in root.findall("link")]
    joints: dict[str, UrdfJoint] = {}
    for j in root.findall("joint"):
        name = j.get("name", "")
        jtype = j.get("type", "")
        limit = j.find("limit")
        lo, hi = -np.inf, np.inf
        if jtype in ("revolute", "prismatic"):
            if limit is None:
                raise HandSpecError(f"urdf.joint[{name}].limit: required for {jtype} joints")
            lo, hi = float(limit.get("lower", "nan")), float(limit.get("upper", "nan"))
            if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
                raise HandSpecError(f"urdf.joint[{name}].limit: invalid [{lo}, {hi}]")
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            raise HandSpecError(f"urdf.joint[{name}]: needs <parent> and <child>")
        joints[name] = UrdfJoint(name, jtype, parent.get("link", ""), child.get("link", ""), lo, hi)
    collisions: list[CollisionPrimitive] = []
    for lk in root.findall("link"):
        lname = lk.get("name", "")
        for i, col in enumerate(lk.findall("collision")):
            where = f"urdf.link[{lname}].collision[{i}]"
            origin = col.find("origin")
            xyz = _floats(origin.get("xyz") if origin is not None else None, 3, where + ".xyz")
            rpy = _floats(origin.get("rpy") if origin is not None else None, 3, where + ".rpy")
            T = np.eye(4)
            T[:3, :3] = rpy_to_matrix(rpy)
            T[:3, 3] = xyz
            geom = col.find("geometry")
            if geom is None or len(geom) == 0:
                raise HandSpecError(f"{where}.geometry: missing")
            g = geom[0]
            if g.tag == "box":
                size = _floats(g.get("size"), 3, where + ".box.size")
                collisions.append(CollisionPrimitive(lname, "box", size, T))
            elif g.tag == "capsule":
                size = (float(g.get("radius", "nan")), float(g.get("length", "nan")))
                if not all(np.isfinite(size)) or min(size) < 0:
                    raise HandSpecError(f"{where}.capsule: radius/length must be >= 0")
                collisions.append(CollisionPrimitive(lname, "capsule", size, T))
            elif g.tag == "sphere":
                r = float(g.get("radius", "nan"))
                collisions.append(CollisionPrimitive(lname, "capsule", (r, 0.0), T))
            else:
                raise HandSpecError(
                    f"{where}.geometry: only box, capsule and sphere are supported (got <{g.tag}>)"
                )
    return UrdfInfo(links, joints, collisions)


# --------------------------------------------------------------------------- spec parsing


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


def _joint_map(d: Any, where: str, actuated: tuple[str, ...]) -> dict[str, float]:
    if d is None:
        return {}
    if not isinstance(d, dict):
        raise HandSpecError(f"{where}: expected a mapping joint -> value")
    out = {}
    for k, v in d.items():
        if k not in actuated:
            raise HandSpecError(f"{where}.{k}: not an actuated joint")
        out[str(k)] = _float(v, f"{where}.{k}")
    return out


def _contacts(items: Any, where: str, links: set[str]) -> tuple[ContactPoint, ...]:
    if not isinstance(items, list) or not items:
        raise HandSpecError(f"{where}: expected a non-empty list of contact points")
    out = []
    for i, c in enumerate(items):
        w = f"{where}[{i}]"
        link = str(_req(c, "link", w))
        if link not in links:
            raise HandSpecError(f"{w}.link: link '{link}' not in URDF")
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
    links = set(urdf.links)
    movable = {n for n, j in urdf.joints.items() if j.joint_type in ("revolute", "prismatic")}
    for n, j in urdf.joints.items():
        if j.joint_type not in ("revolute", "prismatic", "fixed"):
            raise HandSpecError(f"urdf.joint[{n}].type: '{j.joint_type}' unsupported")

    name = str(_req(raw, "name", "spec"))
    base_link = str(_req(raw, "base_link", "spec"))
    if base_link not in links:
        raise HandSpecError(f"spec.base_link: link '{base_link}' not in URDF")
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

    couplings = []
    followers: set[str] = set()
    for i, c in enumerate(raw.get("couplings") or []):
        w = f"spec.couplings[{i}]"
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

    types_raw = _req(raw, "grasp_types", "spec")
    if not isinstance(types_raw, list) or not types_raw:
        raise HandSpecError("spec.grasp_types: expected a non-empty list")
    grasp_types = []
    seen: set[str] = set()
    for i, t in enumerate(types_raw):
        w = f"spec.grasp_types[{i}]"
        tname = str(_req(t, "name", w))
        if tname in seen:
            raise HandSpecError(f"{w}.name: duplicate grasp type '{tname}'")
        seen.add(tname)
        rng = _req(t, "width_range_m", w)
        if not isinstance(rng, list) or len(rng) != 2:
            raise HandSpecError(f"{w}.width_range_m: expected [min, max]")
        wmin = _float(rng[0], w + ".width_range_m[0]")
        wmax = _float(rng[1], w + ".width_range_m[1]")
        if not 0.0 <= wmin < wmax:
            raise HandSpecError(f"{w}.width_range_m: need 0 <= min < max, got {rng}")
        cons = t.get("constraints") or {}
        fixed = tuple(str(j) for j in (cons.get("fixed") or []))
        for k, j in enumerate(fixed):
            if j not in actuated:
                raise HandSpecError(f"{w}.constraints.fixed[{k}]: '{j}' is not actuated")
        eqs = []
        for k, e in enumerate(cons.get("equal") or []):
            we = f"{w}.constraints.equal[{k}]"
            js = tuple(str(j) for j in _req(e, "joints", we))
            coeffs = tuple(_float(c, we + ".coeffs") for c in e.get("coeffs", [1.0, -1.0]))
            if len(js) != len(coeffs) or not js:
                raise HandSpecError(f"{we}: joints and coeffs must have equal length")
            for j in js:
                if j not in actuated:
                    raise HandSpecError(f"{we}.joints: '{j}' is not actuated")
            eqs.append(LinearEquality(js, coeffs, _float(e.get("value", 0.0), we + ".value")))
        contacts = _req(t, "contact_points", w)
        side_a = _contacts(
            _req(contacts, "side_a", w + ".contact_points"), w + ".contact_points.side_a", links
        )
        side_b = _contacts(
            _req(contacts, "side_b", w + ".contact_points"), w + ".contact_points.side_b", links
        )
        clinks = tuple(str(lk) for lk in (t.get("contact_links") or []))
        for k, lk in enumerate(clinks):
            if lk not in links:
                raise HandSpecError(f"{w}.contact_links[{k}]: link '{lk}' not in URDF")
        missing = {c.link for c in side_a + side_b} - set(clinks)
        if missing:
            raise HandSpecError(
                f"{w}.contact_links: must include the contact point link '{sorted(missing)[0]}'"
            )
        t_app = t.get("approach_axis")
        grasp_types.append(
            GraspTypeSpec(
                name=tname,
                feix_id=int(_req(t, "feix_id", w)),
                width_min_m=wmin,
                width_max_m=wmax,
                open_config=_joint_map(t.get("open_config"), w + ".open_config", actuated),
                init_config=_joint_map(_req(t, "init_config", w), w + ".init_config", actuated),
                fixed_joints=fixed,
                equalities=tuple(eqs),
                side_a=side_a,
                side_b=side_b,
                contact_links=clinks,
                approach_axis=None if t_app is None else _vec3(t_app, w + ".approach_axis", True),
                description=str(t.get("description", "")),
            )
        )

    spheres_raw = raw.get("collision_spheres")
    spheres: tuple[CollisionSphere, ...] | None = None
    if spheres_raw is not None:
        out = []
        for i, s in enumerate(spheres_raw):
            w = f"spec.collision_spheres[{i}]"
            lk = str(_req(s, "link", w))
            if lk not in links:
                raise HandSpecError(f"{w}.link: link '{lk}' not in URDF")
            r = _float(_req(s, "radius_m", w), w + ".radius_m")
            if r <= 0:
                raise HandSpecError(f"{w}.radius_m: must be > 0")
            out.append(CollisionSphere(lk, _vec3(_req(s, "centre_m", w), w + ".centre_m"), r))
        spheres = tuple(out)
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
        couplings=tuple(couplings),
        grasp_types=tuple(grasp_types),
        collision_spheres=spheres,
        surface_spacing_m=spacing,
    )
