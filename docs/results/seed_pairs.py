"""Paired comparison of decision models on the same validation trials (contacts_32.md,
"Paired comparison"): per hand, the trials only one of two models gets right, and the exact
two-sided McNemar p-value on them. Validation only.

    python docs/results/seed_pairs.py
"""

from __future__ import annotations

import json
from math import comb
from pathlib import Path

import numpy as np
import torch

from services.scorer.model import load_model
from services.scorer.train import cached_dataset, predict

MODELS = Path("data/scorer/models")
REFERENCE = MODELS / "decision_model.pt"  # H, seed 0
OTHERS = {"H-seed1": MODELS / "experiments/contacts/H_seed1.pt",
          "K32": MODELS / "experiments/contacts/K32.pt",
          "H40": MODELS / "experiments/contacts/H40.pt",
          "H36": MODELS / "experiments/contacts/H36.pt",
          "H32": MODELS / "experiments/contacts/H32.pt"}


def mcnemar_p(only_a: int, only_b: int) -> float:
    """Exact two-sided McNemar test: P(a split at least this uneven | each discordant trial
    a fair coin)."""
    n, k = only_a + only_b, min(only_a, only_b)
    if n == 0:
        return 1.0
    return min(1.0, 2 * sum(comb(n, i) for i in range(k + 1)) / 2 ** n)


def correct(path: Path, ds) -> np.ndarray:
    model = load_model(path)
    beta = predict(model, ds.features, ds.mask, ds.up_grasp, ds.object_grasp, ds.counts)
    return (beta > 0.5) == (ds.labels > 0.5)


def main() -> None:
    torch.set_num_threads(1)
    ds = cached_dataset(Path("data/scorer/v2/validation"), False, "perceived_crease")
    ref = correct(REFERENCE, ds)
    rows = []
    for name, path in OTHERS.items():
        other = correct(path, ds)
        for hand in sorted(set(ds.hands.tolist())):
            sel = ds.hands == hand
            only_h = int(np.sum(ref[sel] & ~other[sel]))
            only_o = int(np.sum(other[sel] & ~ref[sel]))
            rows.append({"model": name, "hand": hand, "trials": int(sel.sum()),
                         "H_correct": int(ref[sel].sum()), "model_correct": int(other[sel].sum()),
                         "only_H_correct": only_h, "only_model_correct": only_o,
                         "mcnemar_p": mcnemar_p(only_h, only_o)})
            r = rows[-1]
            print(f"{name:8s} {hand:9s} H {r['H_correct']}/{r['trials']}  {name} "
                  f"{r['model_correct']}  only H {only_h}  only {name} {only_o}  "
                  f"p {r['mcnemar_p']:.2f}")
    Path(__file__).with_suffix(".json").write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
