"""Instance segmentation on synthetic surface clouds: where the crease cut splits and where it
must not."""

from __future__ import annotations

import numpy as np
import pytest

from services.perception.instances import crease_clusters, euclidean_clusters, segment_instances
from services.perception.server import segmentation

SPACING_M = 0.003  # the fused cloud's voxel size


def box_surface(lo: np.ndarray, hi: np.ndarray, skip: tuple[int, int] | None = (2, 0),
                ) -> tuple[np.ndarray, np.ndarray]:
    """Points on a box's faces on a 3 mm grid with outward normals; ``skip`` = (axis, side)
    leaves out one face (by default the bottom, which stands on the table)."""
    pts, nrm = [], []
    for axis in range(3):
        u, v = [a for a in range(3) if a != axis]
        gu = np.arange(lo[u], hi[u] + 1e-9, SPACING_M)
        gv = np.arange(lo[v], hi[v] + 1e-9, SPACING_M)
        uu, vv = (g.ravel() for g in np.meshgrid(gu, gv, indexing="ij"))
        for side, value in ((0, lo[axis]), (1, hi[axis])):
            if skip == (axis, side):
                continue
            p = np.zeros((len(uu), 3))
            p[:, axis], p[:, u], p[:, v] = value, uu, vv
            n = np.zeros_like(p)
            n[:, axis] = 1.0 if side else -1.0
            pts.append(p)
            nrm.append(n)
    return np.concatenate(pts), np.concatenate(nrm)


def hidden(pts: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Points inside or on the closed box [lo, hi] (covered by it)."""
    return ((pts >= lo - 1e-9) & (pts <= hi + 1e-9)).all(axis=1)


def two_touching_boxes() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Boxes of 6 x 6 x 6 cm and 5 x 4 x 4 cm on a table, touching along x = 0.06."""
    a_lo, a_hi = np.zeros(3), np.array([0.06, 0.06, 0.06])
    b_lo, b_hi = np.array([0.06, 0.01, 0.0]), np.array([0.11, 0.05, 0.04])
    a, a_n = box_surface(a_lo, a_hi)
    b, b_n = box_surface(b_lo, b_hi, skip=None)
    keep_a = ~hidden(a, b_lo, b_hi)  # where the boxes touch, no camera sees either face
    keep_b = ~hidden(b, a_lo, a_hi) & (b[:, 2] > 0)
    pts = np.concatenate([a[keep_a], b[keep_b]])
    nrm = np.concatenate([a_n[keep_a], b_n[keep_b]])
    owner = np.r_[np.zeros(keep_a.sum(), int), np.ones(keep_b.sum(), int)]
    return pts, nrm, owner


def test_touching_boxes_merge_by_distance_but_split_at_the_concave_crease() -> None:
    pts, nrm, owner = two_touching_boxes()
    assert len(np.unique(euclidean_clusters(pts))) == 1  # 8 mm reaches across the contact
    ids = crease_clusters(pts, nrm)
    assert set(np.unique(ids)) == {1, 2}
    for o in (0, 1):  # each box is one instance, and only it
        assert len(np.unique(ids[owner == o])) == 1
    assert ids[owner == 0][0] != ids[owner == 1][0]


def test_convex_edges_and_curved_surfaces_stay_one_instance() -> None:
    box, box_n = box_surface(np.zeros(3), np.array([0.05, 0.04, 0.03]))
    cyl, cyl_n = cylinder_side(np.array([0.2, 0.0, 0.0]), 0.03, 0.08)
    ids = crease_clusters(np.concatenate([box, cyl]), np.concatenate([box_n, cyl_n]))
    assert len(np.unique(ids[: len(box)])) == 1 and len(np.unique(ids[len(box):])) == 1
    assert ids[0] != ids[-1] and (ids > 0).all()


def cylinder_side(centre: np.ndarray, radius_m: float, height_m: float,
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Points on an upright cylinder's side (3 mm grid) with outward normals."""
    theta = np.arange(0, 2 * np.pi, SPACING_M / radius_m)
    z = np.arange(0, height_m + 1e-9, SPACING_M)
    tt, zz = (g.ravel() for g in np.meshgrid(theta, z, indexing="ij"))
    radial = np.column_stack([np.cos(tt), np.sin(tt), np.zeros_like(tt)])
    return centre + radial * radius_m + np.column_stack([0 * tt, 0 * tt, zz]), radial


def test_a_small_piece_cut_off_at_a_crease_rejoins_its_neighbour() -> None:
    # A 1.5 cm peg standing on a big box meets it at a concave crease; under 300 points, it is
    # taken for a piece of the box (noisy normals cut such pieces off real objects).
    base, base_n = box_surface(np.zeros(3), np.array([0.09, 0.09, 0.03]))
    centre = np.array([0.045, 0.045, 0.03])
    peg, peg_n = cylinder_side(centre, 0.008, 0.015)
    # under the peg: hidden; and a 3 mm band around its foot, where voxels mix both surfaces
    seen = np.linalg.norm(base[:, :2] - centre[:2], axis=1) > 0.008 + SPACING_M
    pts, nrm = np.concatenate([base[seen], peg]), np.concatenate([base_n[seen], peg_n])
    assert len(peg) < 300
    assert len(np.unique(crease_clusters(pts, nrm))) == 1
    assert len(np.unique(crease_clusters(pts, nrm, min_segment_points=0, min_points=1))) == 2


def plate_on_slab() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A 10 x 4 cm plate 2 mm thick (a knife blade) lying on a 15 x 15 cm slab's top, seen
    from above: points, normals, colours (grey slab, red plate) and the owner (1 = plate)."""
    g = np.arange(0.0, 0.15 + 1e-9, SPACING_M)
    xx, yy = (a.ravel() for a in np.meshgrid(g, g, indexing="ij"))
    slab = np.column_stack([xx, yy, np.zeros_like(xx)])
    lo, hi = np.array([0.03, 0.05]), np.array([0.13, 0.09])
    hidden = np.all((slab[:, :2] >= lo) & (slab[:, :2] <= hi), axis=1)  # under the plate
    slab = slab[~hidden]
    gx, gy = np.arange(lo[0], hi[0] + 1e-9, SPACING_M), np.arange(lo[1], hi[1] + 1e-9, SPACING_M)
    px, py = (a.ravel() for a in np.meshgrid(gx, gy, indexing="ij"))
    plate = np.column_stack([px, py, np.full_like(px, 0.002)])
    pts = np.concatenate([slab, plate])
    nrm = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
    owner = np.r_[np.zeros(len(slab), int), np.ones(len(plate), int)]
    colours = np.where(owner[:, None] == 1, [200, 40, 30], [120, 120, 120]).astype(np.uint8)
    return pts, nrm, colours, owner


def test_a_differently_coloured_thin_object_lying_on_another_is_cut_off() -> None:
    pts, nrm, colours, owner = plate_on_slab()
    assert (owner == 1).sum() >= 300  # not a fragment that rejoins its neighbour
    assert len(np.unique(crease_clusters(pts, nrm))) == 1  # parallel normals 2 mm apart join
    ids = crease_clusters(pts, nrm, colors=colours)
    assert len(np.unique(ids)) == 2
    for o in (0, 1):
        assert len(np.unique(ids[owner == o])) == 1
    # the same plate painted like the slab: nothing tells them apart
    same = np.full_like(colours, 120)
    assert len(np.unique(crease_clusters(pts, nrm, colors=same))) == 1


def test_a_colour_seam_on_one_surface_does_not_split_an_object() -> None:
    # A box painted half red, half blue (a tool's head and handle): the seam runs across
    # continuous faces, so no pair there is off the other's tangent plane.
    box, box_n = box_surface(np.zeros(3), np.array([0.12, 0.04, 0.03]))
    colours = np.where(box[:, :1] < 0.06, [200, 30, 30], [30, 30, 200]).astype(np.uint8)
    assert len(np.unique(crease_clusters(box, box_n, colors=colours))) == 1


def test_segment_instances_refuses_unknown_methods_and_missing_normals() -> None:
    pts, nrm, _ = two_touching_boxes()
    table = np.zeros(len(pts), bool)
    with pytest.raises(ValueError, match="expected one of euclidean, crease"):
        segment_instances(pts, table, None, method="watershed")
    with pytest.raises(ValueError, match="needs the point normals"):
        segment_instances(pts, table, None, method="crease")
    assert len(np.unique(segment_instances(pts, table, None, normals=nrm,
                                           method="crease"))) == 2
    with pytest.raises(ValueError, match="needs the point colours"):
        segment_instances(pts, table, None, normals=nrm, method="crease_colour")


def test_the_served_segmentation_is_checked_at_start(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ADAVLG_PERCEPTION_SEGMENTATION", "crease")
    assert segmentation() == "crease"
    monkeypatch.setenv("ADAVLG_PERCEPTION_SEGMENTATION", "sam")
    with pytest.raises(ValueError, match="ADAVLG_PERCEPTION_SEGMENTATION"):
        segmentation()
