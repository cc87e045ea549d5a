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
