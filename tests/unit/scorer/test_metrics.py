"""bench scorer's ROC-AUC and ROC curve: ties between scores count half, whatever the order."""

from __future__ import annotations

import numpy as np

from services.scorer.bench import roc_points
from services.scorer.train import roc_auc


def _pairwise_auc(score: np.ndarray, labels: np.ndarray) -> float:
    pos, neg = score[labels > 0.5], score[labels <= 0.5]
    diff = pos[:, None] - neg[None, :]
    return float(np.mean((diff > 0) + 0.5 * (diff == 0)))


def test_a_constant_score_has_auc_one_half_in_any_order() -> None:
    labels = np.array([1.0] * 5 + [0.0] * 5)
    assert roc_auc(np.zeros(10), labels) == 0.5
    assert roc_auc(np.zeros(10), labels[::-1].copy()) == 0.5


def test_auc_with_many_ties_matches_the_pairwise_definition_and_the_curve_area() -> None:
    rng = np.random.default_rng(3)
    # an analytic score that is 0 for half the grasps and takes few values otherwise
    score = np.where(rng.random(400) < 0.5, 0.0, rng.integers(1, 5, 400) / 4)
    labels = (rng.random(400) < 0.3 + 0.4 * score).astype(float)
    expected = _pairwise_auc(score, labels)
    for perm in (np.arange(400), rng.permutation(400), np.argsort(-labels, kind="stable")):
        assert abs(roc_auc(score[perm], labels[perm]) - expected) < 1e-12
        fpr, tpr = roc_points(score[perm], labels[perm])
        assert abs(np.trapezoid(tpr, fpr) - expected) < 1e-12
        assert len(fpr) == len(np.unique(score)) + 1  # one point per distinct threshold
