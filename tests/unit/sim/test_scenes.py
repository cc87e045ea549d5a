"""Scenes: seeded, split-pure, JSON round trips, clutter counts, objects resting on the table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim_harness.objects import RANDOM_URDF, ObjectSpec
from sim_harness.scenes import (
    CLUTTER_LEVELS,
    Scene,
    SceneGenerator,
    generate_scene,
    load_scene_world,
)
from sim_harness.splits import SplitError, procedural_split, random_urdf_split


@pytest.fixture(scope="module")
def random_scene() -> Scene:
    return generate_scene("validation", "random", 4)


def test_regenerating_from_split_level_seed_gives_identical_json(random_scene: Scene) -> None:
    again = generate_scene("validation", "random", 4)
    assert again.to_json() == random_scene.to_json()
    other = generate_scene("validation", "random", 5)
    assert other.to_json() != random_scene.to_json()


def test_save_load_save_is_byte_identical(random_scene: Scene, tmp_path: Path) -> None:
    first = random_scene.save(tmp_path / "a.json")
    second = Scene.load(first).save(tmp_path / "b.json")
    assert first.read_bytes() == second.read_bytes()


def test_loading_places_objects_at_their_saved_final_poses(random_scene: Scene) -> None:
    with load_scene_world(random_scene) as world:
        assert len(world.object_ids) == len(random_scene.objects)
        for body, placed in zip(world.object_ids, random_scene.objects, strict=True):
            assert world.objects[body].spec == placed.spec
            pose = world.pose(body)
            assert pose.position_m.tolist() == list(placed.position_m)
            # PyBullet keeps the base rotation as a matrix: ~1e-16 quaternion round trip.
            np.testing.assert_allclose(pose.orientation_xyzw, placed.orientation_xyzw, atol=1e-12)
        # Saved poses are settled: a second of physics barely moves anything.
        before = {b: world.pose(b).position_m for b in world.object_ids}
        world.step(240)
        moved = max(np.linalg.norm(world.pose(b).position_m - before[b]) for b in world.object_ids)
        assert moved < 0.005


def test_heldout_scene_contains_only_heldout_objects() -> None:
    scene = generate_scene("heldout", "dense", 1_000_003)
    assert scene.seed >= 1_000_000
    for placed in scene.objects:
        spec = placed.spec
        owner = (
            random_urdf_split(spec.seed)
            if spec.kind == RANDOM_URDF
            else procedural_split(spec.seed)
        )
        assert (spec.split, owner) == ("heldout", "heldout"), spec


def test_heldout_generator_refuses_train_objects() -> None:
    generator = SceneGenerator("heldout")
    with pytest.raises(SplitError):
        generator.object("mug", 5)
    with pytest.raises(SplitError):
        generator.object(RANDOM_URDF, 10)
    with pytest.raises(SplitError):
        generator.generate("loose", 1_000_000, objects=[ObjectSpec("mug", 5, "train")])
    assert generator.object("mug", 25_000).split == "heldout"


@pytest.mark.parametrize(
    ("split", "seed"),
    [
        ("heldout", 999_999),
        ("heldout", 0),
        ("train", 1_000_000),
        ("validation", 2_000_000),
        ("train", -1),
    ],
)
def test_scene_seed_must_match_the_split(split: str, seed: int) -> None:
    with pytest.raises(SplitError):
        SceneGenerator(split).generate("loose", seed)


def test_a_tampered_scene_file_mixing_splits_is_rejected(random_scene: Scene) -> None:
    data = random_scene.to_dict()
    data["objects"][0]["spec"] = ObjectSpec("mug", 3, "train").to_dict()
    with pytest.raises(SplitError):
        Scene.from_dict(data)


@pytest.mark.parametrize(
    ("level", "seeds"), [("dense", [0, 1]), ("random", [2, 3]), ("loose", [4, 5])]
)
def test_clutter_levels_have_their_object_counts_resting_on_the_table(
    level: str, seeds: list[int]
) -> None:
    lo, hi = CLUTTER_LEVELS[level]
    generator = SceneGenerator("train")
    for seed in seeds:
        scene, world = generator.build(level, seed)
        with world:
            assert lo <= len(scene.objects) <= hi
            linear, angular = world.velocities()
            assert linear.max() < 0.01 and angular.max() < 0.1
            top = world.table.top_z_m
            for body in world.object_ids:
                bottom, upper = world.aabb(body)
                assert bottom[2] > top - 0.002, world.objects[body].spec  # not through the table
                assert world.pose(body).position_m[2] > top
                assert upper[2] < top + 0.5  # settled, not floating or stacked absurdly
                assert world.table.contains_xy(world.pose(body).position_m[:2])


def test_clutter_counts_cover_their_ranges() -> None:
    # Counts come from the scene rng before any physics, so sample them cheaply.
    from sim_harness.scenes import scene_rng

    for level, (lo, hi) in CLUTTER_LEVELS.items():
        counts = {int(scene_rng("train", level, s).integers(lo, hi + 1)) for s in range(300)}
        assert counts == set(range(lo, hi + 1))
