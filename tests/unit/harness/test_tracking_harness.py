"""The tracking and dynamic benches' scene motions and target pixels (no simulator)."""

from __future__ import annotations

import itertools
from types import SimpleNamespace

import numpy as np

from sim_harness.dynamic import motion_of
from sim_harness.tracking import FRAMES, pick_pixel, scene_motion


def test_scene_motion_turns_about_the_centre_and_then_translates() -> None:
    centre = np.array([0.1, -0.2, 0.0])
    M = scene_motion(2.0, centre, np.array([0.01, 0.0, 0.0]), np.radians(45) / 2.0)
    np.testing.assert_allclose(M[:3, :3] @ centre + M[:3, 3], centre + np.array([0.02, 0.0, 0.0]),
                               atol=1e-12)  # the centre only translates
    np.testing.assert_allclose(np.degrees(np.arctan2(M[1, 0], M[0, 0])), 45.0)
    np.testing.assert_allclose(scene_motion(0.0, centre, np.ones(3), 1.0), np.eye(4),
                               atol=1e-12)


def test_a_shove_comes_at_frame_three_and_stays() -> None:
    motions = motion_of("push", np.random.default_rng(0), np.zeros(3))
    assert len(motions) == FRAMES - 1
    assert all(np.allclose(M, np.eye(4)) for M in motions[:2])
    assert not np.allclose(motions[2], np.eye(4))
    assert all(np.allclose(M, motions[2]) for M in motions[2:])
    conveyor = motion_of("conveyor", np.random.default_rng(0), np.zeros(3))
    steps = [np.linalg.norm(b[:3, 3] - a[:3, 3]) for a, b in itertools.pairwise(conveyor)]
    assert np.allclose(steps, steps[0]) and 0.02 * 0.2 <= steps[0] <= 0.05 * 0.2 + 1e-9


def test_the_target_pixel_lies_deep_inside_the_object() -> None:
    ids = np.full((40, 60), -1, np.int32)
    ids[5:15, 5:50] = 7  # a long bar; its mean is inside, but the deepest pixel is central
    ids[20:40, 0:60] = 3
    frames = [SimpleNamespace(body_id=np.full((40, 60), -1, np.int32)),
              SimpleNamespace(body_id=ids)]
    view, u, v = pick_pixel(frames, 7)
    assert view == 1 and ids[v, u] == 7
    assert 7 <= v <= 12 and 7 <= u <= 47  # at least two pixels from every edge
    assert pick_pixel(frames, 99) is None
