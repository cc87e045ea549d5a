"""The hand poses a replay runs (`datagen.jittered_bases`)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from services.scorer.datagen import jittered_bases


def _records(n: int) -> list[dict]:
    rng = np.random.default_rng(0)
    out = []
    for _ in range(n):
        T = np.eye(4)
        T[:3, :3] = Rotation.random(random_state=rng).as_matrix()
        T[:3, 3] = rng.uniform(-0.3, 0.3, 3)
        out.append({"object_kind": "box", "object_seed": 7, "T_world_base": T.tolist()})
    return out


def test_each_base_moves_and_turns_by_exactly_the_jitter_about_its_own_origin() -> None:
    recs = _records(20)
    T0 = np.array([r["T_world_base"] for r in recs])
    T = jittered_bases(recs, 0.003, 3.0, seed=1)
    np.testing.assert_allclose(np.linalg.norm(T[:, :3, 3] - T0[:, :3, 3], axis=1), 0.003)
    turn = Rotation.from_matrix(T[:, :3, :3] @ np.transpose(T0[:, :3, :3], (0, 2, 1)))
    np.testing.assert_allclose(np.degrees(turn.magnitude()), 3.0)
    assert np.all(T[:, 3] == [0, 0, 0, 1])
    # the directions differ from trial to trial
    assert np.unique(np.round(T[:, :3, 3] - T0[:, :3, 3], 6), axis=0).shape[0] == 20


def test_the_same_seed_gives_the_same_poses_and_no_jitter_gives_the_recorded_ones() -> None:
    recs = _records(5)
    np.testing.assert_array_equal(jittered_bases(recs, 0.002, 2.0, 3),
                                  jittered_bases(recs, 0.002, 2.0, 3))
    assert not np.allclose(jittered_bases(recs, 0.002, 2.0, 3),
                           jittered_bases(recs, 0.002, 2.0, 4))
    np.testing.assert_allclose(jittered_bases(recs, 0.0, 0.0, 3),
                               np.array([r["T_world_base"] for r in recs]), atol=1e-15)
