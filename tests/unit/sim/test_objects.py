"""Object library: split discipline, deterministic geometry, parts as links, sane physics."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
import trimesh

from sim_harness.objects import (
    BROKEN_RANDOM_URDFS,
    KINDS,
    RANDOM_URDF,
    ObjectSpec,
    build_asset,
    objects_for_split,
)
from sim_harness.parts import PROCEDURAL_KINDS
from sim_harness.splits import SplitError, procedural_split, random_urdf_split
from sim_harness.world import World

EXPECTED_PARTS = {
    "mug": ("body", "handle"),
    "cup": ("body", "rim"),
    "bowl": ("body", "base"),
    "bottle": ("body", "cap"),
    "pan": ("body", "handle"),
    "hammer": ("handle", "head"),
    "knife": ("handle", "blade"),
    "spatula": ("handle", "blade"),
    "screwdriver": ("handle", "shaft"),
    "box": ("body",),
    "can": ("body", "lid"),
    "ball": ("body",),
}


@pytest.mark.parametrize(
    ("kind", "seed", "split"),
    [
        ("mug", 10_000, "train"),
        ("mug", 9_999, "validation"),
        ("mug", 19_999, "heldout"),
        ("mug", 20_000, "validation"),
        (RANDOM_URDF, 800, "train"),
        (RANDOM_URDF, 799, "validation"),
        (RANDOM_URDF, 899, "heldout"),
        (RANDOM_URDF, 1000, "heldout"),
        ("mug", 5, "test"),
    ],
)
def test_specs_refuse_objects_outside_their_split(kind: str, seed: int, split: str) -> None:
    with pytest.raises(SplitError):
        ObjectSpec(kind, seed, split)


def test_split_boundaries_are_the_binding_ones() -> None:
    assert [random_urdf_split(i) for i in (0, 799, 800, 899, 900, 999)] == [
        "train",
        "train",
        "validation",
        "validation",
        "heldout",
        "heldout",
    ]
    assert [procedural_split(s) for s in (0, 9_999, 10_000, 19_999, 20_000, 10**9)] == [
        "train",
        "train",
        "validation",
        "validation",
        "heldout",
        "heldout",
    ]


@pytest.mark.parametrize("split", ["train", "validation", "heldout"])
def test_objects_for_split_samples_only_that_split(split: str) -> None:
    specs = objects_for_split(split, np.random.default_rng(0), 200)
    assert {s.split for s in specs} == {split}
    for s in specs:
        owner = random_urdf_split(s.seed) if s.kind == RANDOM_URDF else procedural_split(s.seed)
        assert owner == split
    assert {s.kind for s in specs} == set(KINDS)  # 200 draws reach every kind


def test_every_random_urdf_has_a_finite_mesh_but_the_broken_ones_are_refused() -> None:
    """pybullet_data's random_urdf 168 has only NaN vertices: specs refuse it, draws skip it."""
    finite = {i for i in range(1000) if i not in BROKEN_RANDOM_URDFS and np.isfinite(
        build_asset(ObjectSpec(RANDOM_URDF, i, random_urdf_split(i))).mesh().vertices).all()}
    assert finite == set(range(1000)) - BROKEN_RANDOM_URDFS
    for seed in BROKEN_RANDOM_URDFS:
        with pytest.raises(ValueError, match=f"random_urdf {seed}"):
            ObjectSpec(RANDOM_URDF, seed, random_urdf_split(seed))
    drawn = objects_for_split("train", np.random.default_rng(0), 4000, kinds=(RANDOM_URDF,))
    assert {s.seed for s in drawn}.isdisjoint(BROKEN_RANDOM_URDFS)


@pytest.mark.parametrize("kind", PROCEDURAL_KINDS)
def test_procedural_objects_have_named_convex_parts_and_fit_a_hand(kind: str) -> None:
    asset = build_asset(ObjectSpec(kind, 123, "train"))
    assert asset.part_names == EXPECTED_PARTS[kind]
    mesh, labels = asset.labelled_mesh()
    assert len(labels) == len(mesh.vertices)
    assert set(np.unique(labels)) == set(range(len(asset.part_names)))
    extents = np.sort(mesh.extents)
    assert 0.005 < extents[0] <= 0.10, extents  # something a 0–12 cm aperture can close on
    assert extents[-1] < 0.40, extents
    assert 0.01 < asset.mass_kg < 1.5
    root = ET.parse(asset.urdf_path).getroot()
    assert [link.get("name") for link in root.findall("link")] == list(asset.part_names)
    for link in root.findall("link"):
        collisions = link.findall("collision/geometry/mesh")
        assert collisions
        for element in collisions:
            piece = trimesh.load(asset.urdf_path.parent / element.get("filename"), force="mesh")
            assert piece.is_convex and piece.is_watertight


def test_procedural_geometry_is_a_pure_function_of_kind_and_seed(tmp_path: Path) -> None:
    spec = ObjectSpec("mug", 77, "train")
    first = build_asset(spec).urdf_path.parent
    previous = os.environ["ADAVLG_OBJECT_CACHE"]
    os.environ["ADAVLG_OBJECT_CACHE"] = str(tmp_path)
    try:
        second = build_asset(spec).urdf_path.parent
    finally:
        os.environ["ADAVLG_OBJECT_CACHE"] = previous
    assert first != second
    names = sorted(p.name for p in first.iterdir())
    assert names == sorted(p.name for p in second.iterdir())
    for name in names:
        assert (first / name).read_bytes() == (second / name).read_bytes(), name
    other = build_asset(ObjectSpec("mug", 78, "train")).mesh()
    assert not np.allclose(np.sort(other.extents), np.sort(build_asset(spec).mesh().extents))


def test_world_maps_links_to_parts_and_applies_spec_dynamics() -> None:
    with World() as world:
        body = world.add_object(
            ObjectSpec("hammer", 5, "train", mass_kg=0.5, lateral_friction=0.9), [0.0, 0.0, 0.2]
        )
        loaded = world.objects[body]
        assert loaded.link_part_index == {-1: 0, 0: 1}
        masses = [
            p.getDynamicsInfo(body, link, physicsClientId=world.client_id)[0] for link in (-1, 0)
        ]
        assert sum(masses) == pytest.approx(0.5)
        assert masses[1] > masses[0]  # steel head outweighs the wooden handle
        friction = p.getDynamicsInfo(body, 0, physicsClientId=world.client_id)[1]
        assert friction == pytest.approx(0.9)
        # The base pose is the object frame: the mesh placed at it rests on the table top
        # (within PyBullet's 1 mm collision margin) after settling.
        world.settle()
        lo, _ = world.aabb(body)
        assert -0.002 < lo[2] < 0.003


def test_multiple_worlds_are_independent_and_deterministic() -> None:
    spec = ObjectSpec("can", 8, "train")
    with World() as a, World() as b:
        assert a.client_id != b.client_id
        ba = a.add_object(spec, [0.0, 0.0, 0.2], [0.3, 0.1, 0.0, 0.95])
        bb = b.add_object(spec, [0.0, 0.0, 0.2], [0.3, 0.1, 0.0, 0.95])
        b.add_object(ObjectSpec("ball", 1, "train"), [0.3, 0.3, 0.1])  # only in b, far away
        a.step(200)
        b.step(200)
        pa, pb = a.pose(ba), b.pose(bb)
        np.testing.assert_allclose(pa.position_m, pb.position_m, atol=1e-9)
    with World() as c:
        bc = c.add_object(spec, [0.0, 0.0, 0.2], [0.3, 0.1, 0.0, 0.95])
        c.step(200)
        assert c.pose(bc).position_m.tolist() == pa.position_m.tolist()
