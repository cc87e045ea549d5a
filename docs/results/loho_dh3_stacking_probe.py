"""Is leave-dh3-out short of 85 % for want of calibration, or of ranking? (dh3_ceiling.md,
section 7.) On dh3 validation trials only: the served `loho_dh3.pt` at beta > 0.5 against the
best threshold chosen on the same trials, and beta's logit plus w x the standardised
force-closure score (the best w and threshold chosen on the same trials: an upper bound, not a
model). Run from the repository root: ``python docs/results/loho_dh3_stacking_probe.py``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from services.scorer.bench import best_threshold
from services.scorer.model import load_model
from services.scorer.train import cached_dataset, force_closure_score, predict, roc_auc


def main() -> None:
    torch.set_num_threads(2)
    model = load_model(Path("data/scorer/models/loho_dh3.pt"))
    ds = cached_dataset(Path("data/scorer/v2/validation"), model.config.closing)
    beta = predict(model, ds.features, ds.mask, ds.up_grasp, ds.object_grasp, ds.counts)
    beta = np.clip(beta.astype(np.float64), 1e-6, 1 - 1e-6)
    sel = ds.hands == "dh3"
    y, z = ds.labels[sel], np.log(beta / (1 - beta))[sel]
    fc = force_closure_score(ds)[sel]
    fc = np.nan_to_num(fc, nan=float(np.nanmin(fc)))
    fc = (fc - fc.mean()) / fc.std()

    def accuracy(score: np.ndarray, threshold: float) -> float:
        return float(np.mean((score > threshold) == (y > 0.5)))

    rows = {"trials": int(sel.sum()), "beta>0.5": accuracy(z, 0.0),
            "best threshold": accuracy(z, best_threshold(z, y)), "auc": roc_auc(z, y),
            "force_closure auc": roc_auc(fc, y), "logit + w fc": {}}
    for w in (0.25, 0.5, 1.0, 2.0, 4.0):
        s = z + w * fc
        rows["logit + w fc"][str(w)] = {
            "best-threshold accuracy": accuracy(s, best_threshold(s, y)), "auc": roc_auc(s, y)}
    print(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
