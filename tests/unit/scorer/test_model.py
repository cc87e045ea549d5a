"""Decision model: shapes, masking, CAMP pooling, and a model that can learn contact structure."""

from __future__ import annotations

import numpy as np
import torch

from services.scorer.model import DecisionModel
from services.scorer.train import HoiDataset, evaluate, force_closure_score, predict, train_model


def test_padding_does_not_change_the_score() -> None:
    torch.manual_seed(0)
    model = DecisionModel().eval()
    x = torch.randn(1, 10, 12)
    mask = torch.ones(1, 10, dtype=torch.bool)
    padded = torch.cat([x, torch.randn(1, 6, 12)], dim=1)
    pmask = torch.cat([mask, torch.zeros(1, 6, dtype=torch.bool)], dim=1)
    with torch.no_grad():
        a, b = model(x, mask), model(padded, pmask)
        empty = model(torch.zeros(1, 4, 12), torch.zeros(1, 4, dtype=torch.bool))
    assert torch.allclose(a, b, atol=1e-5)
    assert torch.isfinite(empty).all()


def _synthetic(n: int, rng: np.random.Generator) -> HoiDataset:
    """Stable iff the contacts sit on both sides of the hand's closing axis (x)."""
    feats = np.zeros((n, 16, 12), np.float32)
    labels = np.zeros(n, np.float32)
    for i in range(n):
        two_sided = rng.random() < 0.5
        xs = rng.uniform(0.01, 0.04, 16) * (np.where(rng.random(16) < 0.5, -1, 1)
                                            if two_sided else 1)
        feats[i, :, 0] = xs
        feats[i, :, 1:3] = rng.normal(0, 0.01, (16, 2))
        feats[i, :, 3] = np.sign(xs)
        labels[i] = float(two_sided)
    return HoiDataset(feats, np.ones((n, 16), bool), labels, np.array(["toy"] * n))


def test_training_learns_a_contact_rule_and_beats_chance() -> None:
    rng = np.random.default_rng(0)
    train, test = _synthetic(256, rng), _synthetic(128, rng)
    model = train_model(train, epochs=8, batch=32, lr=3e-3)
    rows = evaluate(predict(model, test.features, test.mask), test)
    assert rows["toy"]["accuracy"] > 0.85 and rows["toy"]["auc"] > 0.9
    fc = force_closure_score(test)
    assert fc.shape == (128,) and np.all(fc <= 1.0)
