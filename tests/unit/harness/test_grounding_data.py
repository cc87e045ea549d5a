"""Grounding training data: labelled instances from a simulated scene, resumable shards."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from services.perception.grounding import CATEGORIES, FEATURES, PARTS
from sim_harness.grounding_data import load_shards, write_shard


def test_a_shard_holds_labelled_instances_and_is_not_made_twice(tmp_path: Path) -> None:
    shard, n = write_shard("train", 0, tmp_path, scenes_per_shard=1)  # scene 500000: dense
    assert (shard, n > 3) == (0, True)
    (tmp_path / "train" / "shard_00001.tmp.npz").write_bytes(b"half-written")  # a killed run
    records = load_shards("train", tmp_path)
    assert len(records) == n
    for r in records:
        assert r["features"].shape[1] == FEATURES and len(r["part"]) == len(r["features"])
        assert 0 <= r["category"] < len(CATEGORIES)
        labelled = r["part"] >= 0
        if CATEGORIES[r["category"]] == "other":  # random meshes have no parts
            assert not labelled.any()
        else:
            assert labelled.mean() > 0.8 and r["part"].max() < len(PARTS)
    before = (tmp_path / "train" / "shard_00000.npz").stat().st_mtime_ns
    assert write_shard("train", 0, tmp_path, scenes_per_shard=1) == (0, -1)
    assert (tmp_path / "train" / "shard_00000.npz").stat().st_mtime_ns == before
    assert np.isfinite(np.concatenate([r["features"] for r in records])).all()
