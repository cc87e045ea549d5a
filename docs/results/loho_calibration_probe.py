"""Few-shot probe (docs/results/loho_by_type.md): does a per-type offset on the logit, fitted
on a few of the left-out hand's own *training-split* trials, fix the zero-shot calibration of
a leave-one-hand-out model? Evaluated on validation only. This is no longer leave-one-hand-out
(it sees trials of the hand) and is reported apart. Run from the repository root:
``python docs/results/loho_calibration_probe.py [per_type_trials]`` (default 50)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

import services.scorer.train as train_lib
from services.scorer.model import load_model

sys.path.insert(0, str(Path(__file__).parent))
from loho_by_type import plain_loho, rows_types


def logits(model: object, ds: train_lib.HoiDataset, sel: np.ndarray) -> np.ndarray:
    beta = train_lib.predict(model, ds.features[sel], ds.mask[sel], ds.up_grasp[sel],
                             ds.object_grasp[sel], ds.counts[sel]).astype(np.float64)
    beta = np.clip(beta, 1e-6, 1 - 1e-6)
    return np.log(beta / (1 - beta))


def fit_offset(z: np.ndarray, y: np.ndarray, steps: int = 300) -> float:
    """The offset b maximising the likelihood of y under sigmoid(z + b) (1-D Newton)."""
    b = 0.0
    for _ in range(steps):
        p = 1 / (1 + np.exp(-np.clip(z + b, -50, 50)))
        g, h = float((y - p).sum()), float((p * (1 - p)).sum()) + 1e-6
        b += g / h
    return float(np.clip(b, -20, 20))


def main(per_type: int) -> None:
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    train, train_types = rows_types(Path("data/scorer/v2/train"))
    val, val_types = rows_types(Path("data/scorer/v2/validation"))
    print("| left-out hand | calibration trials (training split) | validation trials | "
          "zero-shot accuracy | per-type offset accuracy | always negative |")
    print("|---|---|---|---|---|---|")
    for hand in ("allegro", "dh3", "inspire", "parallel"):
        model = load_model(plain_loho(hand))
        vsel = np.flatnonzero(val.hands == hand)
        zv, yv, tv = logits(model, val, vsel), val.labels[vsel] > 0.5, val_types[vsel]
        calib = []
        for t in sorted(set(train_types[train.hands == hand].tolist())):
            rows = np.flatnonzero((train.hands == hand) & (train_types == t))
            calib.extend(rng.choice(rows, size=min(per_type, len(rows)), replace=False))
        calib = np.array(calib)
        zc, yc, tc = logits(model, train, calib), train.labels[calib], train_types[calib]
        offset = {t: fit_offset(zc[tc == t], yc[tc == t]) for t in set(tc.tolist())}
        zcal = zv + np.array([offset.get(t, 0.0) for t in tv])
        print(f"| {hand} | {len(calib)} | {len(vsel)} | {((zv > 0) == yv).mean():.1%} | "
              f"{((zcal > 0) == yv).mean():.1%} | {(~yv).mean():.1%} |")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 50)
