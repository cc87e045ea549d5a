"""Which models a `scorer train` run makes, and on which hands."""

from __future__ import annotations

from pathlib import Path

import pytest

from services.commands import training_jobs

OUT = Path("models/decision_model.pt")


def test_suite_makes_joint_single_and_leave_one_out_models_per_own_hand() -> None:
    jobs = training_jobs("joint,single,loho", ["a", "b", "c"], [], OUT)
    assert jobs[0] == ("joint", ["a", "b", "c"], OUT)
    assert ("single", ["b"], OUT.parent / "single_b.pt") in jobs
    assert ("loho", ["a", "c"], OUT.parent / "loho_b.pt") in jobs
    assert len(jobs) == 7


def test_an_extra_hand_trains_every_model_but_gets_none_of_its_own() -> None:
    jobs = training_jobs("joint,single,loho", ["a", "b", "x"], ["x"], OUT)
    paths = [p.name for _, _, p in jobs]
    assert "single_x.pt" not in paths and "loho_x.pt" not in paths
    kinds = {p.name: hands for _, hands, p in jobs}
    assert kinds["decision_model.pt"] == ["a", "b", "x"]
    assert kinds["loho_a.pt"] == ["b", "x"] and kinds["single_a.pt"] == ["a"]
    # an extra hand need not be listed among the hands
    assert training_jobs("joint", ["a"], ["x"], OUT) == [("joint", ["a", "x"], OUT)]


def test_an_unknown_model_kind_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match="'lohoo'"):
        training_jobs("joint,lohoo", ["a"], [], OUT)


def test_training_roots_concatenate_and_refuse_objects_of_other_splits() -> None:
    import numpy as np

    from services.scorer.train import HoiDataset, concat_datasets, foreign_objects

    def ds(n: int, hand: str) -> HoiDataset:
        return HoiDataset(np.zeros((n, 4, 12), np.float32), np.ones((n, 4), bool),
                          np.arange(n, dtype=np.float32), np.array([hand] * n),
                          np.zeros(n, np.float32), np.zeros((n, 3), np.float32),
                          np.zeros((n, 6), np.float32))

    both = concat_datasets([ds(2, "dh3"), ds(3, "parallel")])
    assert len(both) == 5 and both.hands.tolist() == ["dh3"] * 2 + ["parallel"] * 3
    assert both.labels.tolist() == [0, 1, 0, 1, 2]
    records = [{"object_kind": "mug", "object_seed": 5},
               {"object_kind": "mug", "object_seed": 25_000},
               {"object_kind": "random_urdf", "object_seed": 850}]
    assert foreign_objects(records) == [("mug", 25_000, "heldout"),
                                        ("random_urdf", 850, "validation")]
    assert foreign_objects(records[:1]) == []
    # a clutter trial's neighbours are objects too: a held-out one must not reach training
    clutter = [{"object_kind": "mug", "object_seed": 5,
                "neighbours": [{"kind": "bowl", "seed": 30_000}]}]
    assert foreign_objects(clutter) == [("bowl", 30_000, "heldout")]


def test_training_roots_take_repeat_counts_and_refuse_bad_ones() -> None:
    from pathlib import Path

    import pytest

    from services.commands import training_roots

    assert training_roots("data/scorer/train, data/scorer/train_clutter*4") == [
        (Path("data/scorer/train"), 1), (Path("data/scorer/train_clutter"), 4)]
    for bad in ("a*0", "a*x", "a*", " , "):
        with pytest.raises(ValueError):
            training_roots(bad)
