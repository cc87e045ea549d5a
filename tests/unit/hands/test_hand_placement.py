"""Key acceptance test of the hand models: for every built-in hand, grasp type and >= 3 widths,
map a CGR on a box of that width, place the URDF in PyBullet (DIRECT) at the mapped pose with
the mapped joints (followers included), and check that

* every link carrying a contact point of side A / side B touches its own face of the box
  (getClosestPoints distance within [-3, +3] mm, closest point on that face),
* no link penetrates the box deeper than 3 mm,
* no link outside the type's contact links touches the box (distance > 0).

The box spans the grasp width along the closing direction and the FK'd contact points
(+- 8 mm) in the other two directions, so it stands for the local patch the CGR describes."""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest
import torch

from services.hands.model import HandModel
from services.hands.registry import load_hand
from services.hands.tables import contact_geometry
from services.mapper.core import CGRs, MapperConstraints, MapperOptions, map_grasps

TOUCH_TOL_M = 0.003
PENETRATION_TOL_M = 0.003
BOX_MARGIN_M = 0.008


@dataclass
class PlacementResult:
    width_m: float
    side_dist_m: dict[str, float]  # per contact-point link: distance to its own face
    link_dist_m: dict[str, float]  # per link: min signed distance to the box
    contact_links: set[str]
    problems: list[str]


def _rotation_to_quat(R: np.ndarray) -> list[float]:
    from scipy.spatial.transform import Rotation

    return list(Rotation.from_matrix(R).as_quat())  # x, y, z, w as PyBullet expects


def place_and_measure(hand: HandModel, type_index: int, width_m: float) -> PlacementResult:
    gt = hand.grasp_types[type_index]
    # CGR of a box of width w centred at the origin: contact on its -x face, closing +x,
    # approaching from above (-z).
    cgrs = CGRs(
        np.array([[-width_m / 2, 0.0, 0.0]]),
        np.array([[0.0, 0.0, -1.0]]),
        np.array([[1.0, 0.0, 0.0]]),
        np.array([width_m]),
        np.array([1.0]),
    )
    res = map_grasps(
        cgrs,
        hand,
        constraints=MapperConstraints(allowed_grasp_types=[gt.name]),
        # Geometry across the type's whole range: no opening margin for this check.
        options=MapperOptions(depths_m=np.array([0.0]), check_collisions=False,
                              opening_margin_m=0.0),
    )
    assert len(res) == 1, f"{gt.name} at {width_m}: mapper returned {len(res)} grasps"
    T, q = res.T_world_base[0], res.q_full[0]
    with torch.no_grad():
        g = contact_geometry(hand, gt, torch.as_tensor(q[None]))
    s_world = np.concatenate([g.s_a[0].numpy(), g.s_b[0].numpy()]) @ T[:3, :3].T + T[:3, 3]
    lo = s_world.min(axis=0) - BOX_MARGIN_M
    hi = s_world.max(axis=0) + BOX_MARGIN_M
    lo[0], hi[0] = -width_m / 2, width_m / 2
    half, centre = (hi - lo) / 2, (hi + lo) / 2

    cid = pb.connect(pb.DIRECT)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "hand.urdf"
            path.write_text(hand.urdf_text)
            body = pb.loadURDF(
                str(path),
                basePosition=T[:3, 3].tolist(),
                baseOrientation=_rotation_to_quat(T[:3, :3]),
                useFixedBase=True,
                physicsClientId=cid,
            )
        names = {}
        link_names = {-1: hand.urdf.links[0]}
        for j in range(pb.getNumJoints(body, physicsClientId=cid)):
            info = pb.getJointInfo(body, j, physicsClientId=cid)
            names[info[1].decode()] = j
            link_names[j] = info[12].decode()
        for jn, val in zip(hand.joint_names, q, strict=True):
            pb.resetJointState(body, names[jn], float(val), physicsClientId=cid)
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half.tolist(), physicsClientId=cid)
        box = pb.createMultiBody(0.0, col, basePosition=centre.tolist(), physicsClientId=cid)
        link_dist: dict[str, float] = {}
        side_dist: dict[str, float] = {}
        side_of = {c.link: -1.0 for c in gt.side_a} | {c.link: 1.0 for c in gt.side_b}
        for li, ln in link_names.items():
            pts = pb.getClosestPoints(body, box, 0.05, linkIndexA=li, physicsClientId=cid)
            if not pts:
                continue
            link_dist[ln] = min(pt[8] for pt in pts)
            if ln in side_of:
                face_x = side_of[ln] * width_m / 2
                on_face = [pt[8] for pt in pts if abs(pt[6][0] - face_x) < 1e-3]
                side_dist[ln] = min(on_face) if on_face else np.inf
    finally:
        pb.disconnect(cid)
    problems = []
    for ln, d in side_dist.items():
        if not -PENETRATION_TOL_M <= d <= TOUCH_TOL_M:
            problems.append(f"contact link {ln} not touching its face (d={d * 1e3:.1f} mm)")
    for ln in side_of:
        if ln not in side_dist:
            problems.append(f"contact link {ln} far from the object")
    for ln, d in link_dist.items():
        if d < -PENETRATION_TOL_M:
            problems.append(f"link {ln} penetrates {-d * 1e3:.1f} mm")
        if ln not in gt.contact_links and d <= 0.0:
            problems.append(f"non-contact link {ln} touches (d={d * 1e3:.1f} mm)")
    return PlacementResult(width_m, side_dist, link_dist, set(gt.contact_links), problems)


def placement_widths(hand: HandModel, type_index: int, n: int = 3) -> np.ndarray:
    gt = hand.grasp_types[type_index]
    lo = max(gt.width_min_m, 0.006)
    return np.linspace(lo + 0.002, gt.width_max_m - 0.002, n)


CASES = [
    (name, t)
    for name in ("parallel", "dh3", "allegro", "inspire")
    for t in range(len(load_hand(name).grasp_types))
]


@pytest.mark.parametrize(("hand_name", "type_index"), CASES)
def test_mapped_grasp_touches_both_faces(hand_name: str, type_index: int) -> None:
    hand = load_hand(hand_name)
    failures = []
    for width_m in placement_widths(hand, type_index, 3):
        res = place_and_measure(hand, type_index, float(width_m))
        failures += [f"w={width_m * 1e3:.1f} mm: {p}" for p in res.problems]
    assert not failures, f"{hand_name}/{hand.grasp_types[type_index].name}: " + "; ".join(failures)
