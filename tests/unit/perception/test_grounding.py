"""Grounding core: phrases to categories and parts, instance choice, functional CGRs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from services.embedding import default_embedder
from services.perception.cgr import SceneCgrs
from services.perception.grounding import (
    CATEGORIES,
    FEATURES,
    PART_APPROACH_TILTS_DEG,
    PARTS,
    GroundingNet,
    InstanceReading,
    ground,
    instance_features,
    load_model,
    phrase_categories,
    phrase_part,
    read_instances,
    sample_part_cgrs,
    save_model,
)
from services.perception.server import instance_labels


@pytest.fixture(scope="module")
def embed():
    return default_embedder().encode


def _reading(inst: int, category: str, n: int, handle_rows: slice | None = None,
             rgb: tuple[int, int, int] = (128, 128, 128)) -> InstanceReading:
    cats = np.full(len(CATEGORIES), 0.01)
    cats[CATEGORIES.index(category)] = 1.0
    parts = np.zeros((n, len(PARTS)))
    parts[:, PARTS.index("body")] = 1.0
    if handle_rows is not None:
        parts[handle_rows] = 0.0
        parts[handle_rows, PARTS.index("handle")] = 1.0
    return InstanceReading(inst, cats / cats.sum(), parts, np.array(rgb, np.float64))


def _scene() -> tuple[list[InstanceReading], np.ndarray, np.ndarray, np.ndarray]:
    """Instance 1: a red mug (points 0-99, handle 80-99); 2: a blue mug (100-199); 3: a
    hammer (200-299). One CGR per point."""
    ids = np.repeat([1, 2, 3], 100).astype(np.int32)
    readings = [_reading(1, "mug", 100, slice(80, 100), (200, 30, 30)),
                _reading(2, "mug", 100, slice(80, 100), (30, 60, 210)),
                _reading(3, "hammer", 100)]
    return readings, ids, ids.copy(), np.arange(300, dtype=np.int64)


def test_phrases_map_to_categories_and_parts(embed) -> None:
    p = phrase_categories("the frying pan", embed)
    assert CATEGORIES[int(np.argmax(p))] == "pan"
    assert CATEGORIES[int(np.argmax(phrase_categories("coffee mug", embed)))] == "mug"
    assert phrase_categories("the zorblat", embed) is None
    assert phrase_part("handle", embed) == "handle"
    assert phrase_part("its cap", embed) == "cap"
    assert phrase_part("whole", embed) == ""
    assert phrase_part("", embed) == ""


def test_the_named_category_and_colour_choose_the_instance(embed) -> None:
    readings, ids, cgr_ids, cgr_idx = _scene()
    assert ground(readings, ids, cgr_ids, cgr_idx, "hammer", "", embed).instance_id == 3
    assert ground(readings, ids, cgr_ids, cgr_idx, "the blue mug", "", embed).instance_id == 2
    assert ground(readings, ids, cgr_ids, cgr_idx, "red mug", "", embed).instance_id == 1


def test_functional_cgrs_lie_on_the_part(embed) -> None:
    readings, ids, cgr_ids, cgr_idx = _scene()
    g = ground(readings, ids, cgr_ids, cgr_idx, "red mug", "handle", embed)
    assert g.part == "handle"
    assert set(g.cgr_rows.tolist()) == set(range(80, 100))
    assert g.note == ""
    whole = ground(readings, ids, cgr_ids, cgr_idx, "red mug", "", embed)
    assert set(whole.cgr_rows.tolist()) == set(range(100))
    said_whole = ground(readings, ids, cgr_ids, cgr_idx, "red mug", "whole", embed)
    assert set(said_whole.cgr_rows.tolist()) == set(range(100)) and said_whole.note == ""


def test_the_chosen_instances_own_cgrs_replace_the_scenes(embed) -> None:
    readings, ids, cgr_ids, cgr_idx = _scene()
    asked = []

    def own(instance_id: int) -> SceneCgrs:  # two CGRs per point of the blue mug's handle
        asked.append(instance_id)
        rows = np.repeat(np.arange(180, 200), 2)
        z3 = np.zeros((len(rows), 3), np.float32)
        return SceneCgrs(z3, z3, z3, np.full(len(rows), 0.02, np.float32),
                         np.full(len(rows), 0.5, np.float32),
                         np.full(len(rows), instance_id, np.int32), rows.astype(np.int64))

    g = ground(readings, ids, cgr_ids, cgr_idx, "blue mug", "handle", embed, instance_cgrs=own)
    assert asked == [2] and g.cgrs is not None and len(g.cgrs) == 40
    assert sorted(g.cgr_rows.tolist()) == list(range(40))  # rows of its own set
    assert ground(readings, ids, cgr_ids, cgr_idx, "blue mug", "handle", embed).cgrs is None


def test_no_cgr_on_the_part_keeps_the_nearest_and_says_so(embed) -> None:
    readings, ids, cgr_ids, cgr_idx = _scene()
    cgr_idx = cgr_idx.copy()
    cgr_idx[82:100] = 10  # only two of instance 1's CGRs still touch its handle
    g = ground(readings, ids, cgr_ids, cgr_idx, "red mug", "handle", embed)
    assert set(g.cgr_rows.tolist()) == {80, 81} and g.note == ""
    cgr_idx[80:82] = 10  # none
    g = ground(readings, ids, cgr_ids, cgr_idx, "red mug", "handle", embed)
    assert len(g.cgr_rows) == 8 and "no CGR lies on the handle" in g.note


def test_cgrs_are_sampled_across_a_thin_part(embed) -> None:
    """A mug: a cylinder wall and a 1 cm thick handle bar beside it; the scene sampler found
    nothing on the handle, the part sampler pinches across it, approached from outside."""
    rng = np.random.default_rng(0)
    a = rng.uniform(0, 2 * np.pi, 800)
    z = rng.uniform(0, 0.1, 800)
    body = np.stack([0.04 * np.cos(a), 0.04 * np.sin(a), z], 1)
    handle = np.stack([rng.uniform(0.055, 0.065, 200), rng.uniform(-0.005, 0.005, 200),
                       rng.uniform(0.02, 0.08, 200)], 1)
    points = np.concatenate([body, handle])
    ids = np.ones(1000, np.int32)
    reading = _reading(1, "mug", 1000, slice(800, 1000))
    g = ground([reading], ids, np.zeros(0, np.int32), np.zeros(0, np.int64), "mug", "handle",
               embed, points_m=points)
    c = g.part_cgrs
    assert len(c) > 10 and (c.point_indices >= 800).all()
    assert np.all((c.widths_m > 0.004) & (c.widths_m < 0.03))  # across the bar, not the mug
    # every CGR is a valid one: unit approach and baseline, perpendicular (the mapper checks)
    assert np.allclose(np.linalg.norm(c.approaches, axis=1), 1, atol=1e-5)
    assert np.abs(np.einsum("ij,ij->i", c.approaches, c.baselines)).max() < 1e-5
    straight = c.approaches[::len(PART_APPROACH_TILTS_DEG) + 1]  # untilted: toward the body
    assert (straight[:, 0] < -0.5).mean() > 0.5


def test_a_named_instance_overrides_the_phrase_and_an_unknown_one_is_refused(embed) -> None:
    readings, ids, cgr_ids, cgr_idx = _scene()
    assert ground(readings, ids, cgr_ids, cgr_idx, "hammer", "", embed, 2).instance_id == 2
    with pytest.raises(LookupError, match="instance 9"):
        ground(readings, ids, cgr_ids, cgr_idx, "hammer", "", embed, 9)
    with pytest.raises(LookupError):
        ground([], ids, cgr_ids, cgr_idx, "hammer", "", embed)


def test_features_do_not_depend_on_the_objects_yaw() -> None:
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(300, 3)) * [0.05, 0.01, 0.02] + [0.3, -0.1, 0.05]
    normals = rng.normal(size=(300, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    a = instance_features(pts, normals, 0.0)
    c, s = np.cos(1.1), np.sin(1.1)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    b = instance_features(pts @ R.T, normals @ R.T, 0.0)
    # the same up to the arbitrary sign of the major axis (x, y flip together)
    assert np.allclose(np.abs(a), np.abs(b), atol=1e-6)


def test_the_model_round_trips_and_refuses_another_vocabulary(tmp_path: Path) -> None:
    model = GroundingNet(16)
    path = tmp_path / "g.pt"
    save_model(model, path, {"note": "test"})
    loaded = load_model(path)
    x = torch.zeros(1, 32, FEATURES)
    assert torch.allclose(model(x)[0], loaded(x)[0])
    blob = torch.load(path, weights_only=True)
    blob["config"]["parts"] = ["handle"]
    torch.save(blob, path)
    with pytest.raises(ValueError, match="other categories, parts"):
        load_model(path)


def test_read_instances_gives_a_distribution_per_instance_and_part_per_point() -> None:
    rng = np.random.default_rng(1)
    pts = np.concatenate([rng.normal(size=(50, 3)) * 0.02, rng.normal(size=(70, 3)) * 0.02 + 0.2])
    normals = np.tile([0.0, 0.0, 1.0], (120, 1))
    ids = np.repeat([1, 2], [50, 70]).astype(np.int32)
    colors = np.zeros((120, 3), np.uint8)
    out = read_instances(GroundingNet(16), pts, normals, colors, ids, -0.1)
    assert [r.instance_id for r in out] == [1, 2]
    assert all(np.isclose(r.category_probabilities.sum(), 1.0) for r in out)
    assert out[1].part_probabilities.shape == (70, len(PARTS))


def test_part_cgrs_have_surface_under_the_contact() -> None:
    """A 8 x 20 x 8 cm box seen from above and one side: sliced along its length, each
    section is an L, and a section's extreme along one axis at the middle of the other is
    empty space (most such pinches sat 2-4 cm off the box); none is placed there."""
    rng = np.random.default_rng(1)
    top = np.stack([rng.uniform(-0.04, 0.04, 1500), rng.uniform(-0.1, 0.1, 1500),
                    np.full(1500, 0.08)], 1)
    side = np.stack([np.full(1500, 0.04), rng.uniform(-0.1, 0.1, 1500),
                     rng.uniform(0.0, 0.08, 1500)], 1)
    points = np.concatenate([top, side])
    rows = np.arange(len(points))
    c = sample_part_cgrs(points, rows, rows, 1)
    assert len(c) > 0
    gap_m = np.linalg.norm(c.contact_points_m[:, None] - points[None], axis=2).min(axis=1)
    assert gap_m.max() <= 0.01 + 1e-6  # a finger's contact on the seen surface
    assert len(c.point_indices) == len(c) and (c.instance_ids == 1).all()


def test_instances_list_the_categories_they_may_also_be() -> None:
    def reading(inst: int, probs: dict[str, float]) -> InstanceReading:
        p = np.zeros(len(CATEGORIES))
        for name, v in probs.items():
            p[CATEGORIES.index(name)] = v
        return InstanceReading(inst, p, np.zeros((1, len(PARTS))), np.zeros(3))

    labels = instance_labels([reading(1, {"box": 0.6, "cup": 0.3, "other": 0.1}),
                              reading(2, {"mug": 0.4, "other": 0.35, "cup": 0.22, "bowl": 0.03}),
                              reading(3, {"other": 0.96, "can": 0.04})])
    assert labels == {1: ("box", ["cup"]), 2: ("", ["mug", "cup"]), 3: ("", [])}
