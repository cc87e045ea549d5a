"""dh3-only probe (docs/results/dh3_ceiling.md, section 16): how does dh3 validation accuracy
grow with the number of training objects? Section 13's plain recipe (rendered clouds as
served, object context, natural label weights, 2 mm coordinate noise, up to 30 % of the
contacts dropped, AdamW lr 3e-3, cosine) on a random ``FRACTION`` of dh3's training
*objects* (the trials of an object stay together: validation is on other objects), with the
epochs scaled by 1 / FRACTION so every run takes the same number of gradient steps as the
full run's 40 epochs. Validation only. From the repository root:
``python docs/results/dh3_learning_curve_probe.py FRACTION [SEED]`` (e.g. ``0.25``, ``0.5``);
results are added to ``dh3_learning_curve_probe.json``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import torch

import services.scorer.train as train_lib
from services.scorer.model import ModelConfig

sys.path.insert(0, str(Path(__file__).parent))
from dh3_ceiling_mesh_probe import ROOTS, dh3_dataset  # section 1's loader
from dh3_outcome_heads_probe import CACHE  # section 13's rendered cache

FULL_EPOCHS = 40


def trial_objects(roots: list[str], labels: np.ndarray) -> np.ndarray:
    """str [N]: each dh3 trial's object (kind and seed), in the order `dh3_dataset` builds
    the trials (`build_dataset`: group by group), checked against that dataset's labels."""
    records = [r for root in roots for r in train_lib.load_records(Path(root))
               if r["hand"] == "dh3"]
    ordered = [records[i] for idx in train_lib.record_groups(records).values() for i in idx]
    if not np.array_equal(np.array([r["label"] for r in ordered], np.float32), labels):
        raise SystemExit(f"the cached dataset's trials are not these records: delete {CACHE}")
    return np.array([f"{r['object_kind']}/{r['object_seed']}" for r in ordered])


def main(fraction: float, seed: int = 0) -> None:
    if not 0 < fraction <= 1:
        raise SystemExit(f"FRACTION must be in (0, 1], not {fraction}")
    train = dh3_dataset(ROOTS, CACHE / "train.npz", "rendered")
    val = dh3_dataset(["data/scorer/v2/validation"], CACHE / "validation.npz", "rendered")
    objects = trial_objects(ROOTS, train.labels)
    names = np.unique(objects)
    chosen = np.random.default_rng(seed).permutation(names)[:max(1, round(fraction * len(names)))]
    part = train.subset(np.isin(objects, chosen))
    epochs = round(FULL_EPOCHS / fraction)
    torch.set_num_threads(1)
    card = train_lib.train_with_card(
        part, ["dh3"], Path(f"/tmp/dh3_learning_curve/fraction{fraction:g}_seed{seed}.pt"),
        ModelConfig(object_context=True), epochs=epochs, lr=3e-3, evals={"validation": val},
        provenance={"objects": len(chosen), "of_objects": len(names)}, coord_sigma_m=0.002,
        contact_dropout=0.3, label_weights="natural", seed=seed)
    result = {"fraction": fraction, "seed": seed, "objects": len(chosen),
              "of_objects": len(names), "trials": len(part), "epochs": epochs,
              "training_seconds": card["training_seconds"],
              **{name: rows["dh3"] for name, rows in card["eval"].items()}}
    print(json.dumps(result))
    path = Path(__file__).with_suffix(".json")
    stored = json.loads(path.read_text()) if path.exists() else {}
    stored[f"fraction {fraction:g}, seed {seed}"] = result
    path.write_text(json.dumps(stored, indent=1) + "\n")


if __name__ == "__main__":
    main(*(float(a) if i == 0 else int(a) for i, a in enumerate(sys.argv[1:3])))
