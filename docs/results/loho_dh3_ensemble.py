"""Mean-logit ensemble of the leave-dh3-out models on dh3 validation trials (see
loho_dh3_ensemble.md). Validation only."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from services.scorer.model import load_model
from services.scorer.train import cached_dataset, evaluate, predict

MODELS = Path("data/scorer/models")
MEMBERS = [MODELS / "loho_dh3.pt", MODELS / "experiments/crease/suite_H/loho_dh3.pt",
           MODELS / "experiments/closing/loho_dh3.pt",
           MODELS / "experiments/contacts/loho_L32/loho_dh3.pt"]


def main() -> None:
    torch.set_num_threads(2)
    root = Path("data/scorer/v2/validation")
    plain = cached_dataset(root, False, "perceived_crease")
    closing = cached_dataset(root, True, "perceived_crease")
    dh3 = plain.hands == "dh3"
    assert np.array_equal(closing.hands == "dh3", dh3)
    logits, rows = [], {}
    for path in MEMBERS:
        model = load_model(path)
        ds = closing if model.config.closing else plain
        beta = predict(model, ds.features, ds.mask, ds.up_grasp, ds.object_grasp, ds.counts)
        beta = np.clip(beta.astype(np.float64), 1e-7, 1 - 1e-7)
        logits.append(np.log(beta / (1 - beta)))
        rows[str(path)] = evaluate(beta.astype(np.float32), ds)["dh3"]
    mean = 1 / (1 + np.exp(-np.mean(logits, axis=0)))
    rows["ensemble (mean logit of the 4)"] = evaluate(mean.astype(np.float32), plain)["dh3"]
    for name, row in rows.items():
        print(f"{name}: accuracy {100 * row['accuracy']:.1f} %  ROC-AUC {row['auc']:.3f}  "
              f"trials {row.get('trials')}")
    out = Path(__file__).with_suffix(".json")
    out.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
