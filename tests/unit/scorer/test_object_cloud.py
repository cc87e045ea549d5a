"""Training clouds look like perceived ones: what the rig sees, not the whole mesh."""

from __future__ import annotations

import numpy as np
import pytest

from services.scorer.datagen import TABLE_BAND_M
from services.scorer.train import object_cloud
from sim_harness.objects import ObjectSpec
from sim_harness.world import World


@pytest.fixture(scope="module")
def resting_box() -> tuple[tuple, tuple, float]:
    """A training-split box settled on the table: its recorded pose."""
    with World(seed=0) as world:
        body = world.add_object(ObjectSpec("box", 3, "train"), (0.0, 0.0, 0.15))
        world.settle()
        pose = world.pose(body)
        return tuple(pose.position_m), tuple(pose.orientation_xyzw), world.table.top_z_m


def test_rendered_cloud_misses_the_bottom_the_mesh_cloud_has(resting_box):
    pos, quat, top_z_m = resting_box
    seen, seen_n = object_cloud("box", 3, pos, quat)
    full, _ = object_cloud("box", 3, pos, quat, source="mesh")
    assert len(seen) > 100
    # no camera sees the face on the table, and perception gives the band above it to the table
    assert (seen[:, 2] - top_z_m).min() >= TABLE_BAND_M
    assert (full[:, 2] - top_z_m).min() < 0.001
    assert seen[:, 2].mean() > full[:, 2].mean() + 0.002
    # the visible sides are all there: same footprint as the complete surface
    np.testing.assert_allclose(np.ptp(seen[:, :2], axis=0), np.ptp(full[:, :2], axis=0),
                               atol=0.01)
    np.testing.assert_allclose(np.linalg.norm(seen_n, axis=1), 1.0, atol=1e-5)
    # k-NN normals turned toward the cameras point out of a convex box
    outward = np.sum(seen_n * (seen - full.mean(axis=0)), axis=1) > 0
    assert outward.mean() > 0.95


def test_unknown_cloud_source_is_refused(resting_box):
    pos, quat, _ = resting_box
    with pytest.raises(ValueError, match="source"):
        object_cloud("box", 3, pos, quat, source="lidar")


def test_gen_data_refuses_an_unknown_candidate_cloud():
    from services.scorer.datagen import run_shard

    with pytest.raises(ValueError, match="candidates_from"):
        run_shard("parallel", 0, 1, 0, "train", candidates_from="lidar")


def test_a_neighbour_hides_part_of_the_rendered_cloud(resting_box):
    """Clutter trials: the target's cloud is what the rig sees past its neighbours."""
    pos, quat, _ = resting_box
    alone, _ = object_cloud("box", 3, pos, quat)
    # a box of the same kind standing right beside it, between it and some cameras
    beside = [{"kind": "box", "seed": 4, "position_m": [pos[0] + 0.08, pos[1], pos[2]],
               "orientation_xyzw": list(quat)}]
    hidden, _ = object_cloud("box", 3, pos, quat, neighbours=beside)
    assert 100 < len(hidden) < 0.95 * len(alone)
    # what is hidden is on the side facing the neighbour (+x); the far side is all there
    near = (hidden[:, 0] > pos[0]).sum(), (alone[:, 0] > pos[0]).sum()
    far = (hidden[:, 0] < pos[0]).sum(), (alone[:, 0] < pos[0]).sum()
    assert near[0] < 0.9 * near[1]
    assert far[0] > 0.97 * far[1]
    with pytest.raises(ValueError, match="rendered"):
        object_cloud("box", 3, pos, quat, source="mesh", neighbours=beside)


def test_gen_data_refuses_an_unknown_scene_kind_and_clutter_on_the_mesh():
    from services.scorer.datagen import run_shard

    with pytest.raises(ValueError, match="scenes"):
        run_shard("parallel", 0, 1, 0, "train", scenes="kitchen")
    with pytest.raises(ValueError, match="rendered"):
        run_shard("parallel", 0, 1, 0, "train", candidates_from="mesh", scenes="clutter")


def test_clutter_segments_are_named_and_cached_apart(resting_box, tmp_path):
    from services.scorer.train import HOI_CACHE_VERSION, cached_dataset, hoi_cache_version

    pos, quat, _ = resting_box
    beside = [{"kind": "box", "seed": 4, "position_m": [pos[0] + 0.08, pos[1], pos[2]],
               "orientation_xyzw": list(quat)}]
    with pytest.raises(ValueError, match="perceived, perceived_crease, rendered"):
        object_cloud("box", 3, pos, quat, neighbours=beside, segment="watershed")
    with pytest.raises(ValueError, match="perceived_crease"):
        cached_dataset(tmp_path, clutter_segment="watershed")
    # a cache of crease-segmented clutter trials is never taken for one of the served data
    assert hoi_cache_version() == HOI_CACHE_VERSION
    assert hoi_cache_version("perceived_crease") != HOI_CACHE_VERSION
    crease, _ = object_cloud("box", 3, pos, quat, neighbours=beside, segment="perceived_crease")
    assert len(crease) > 100
