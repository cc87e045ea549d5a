"""Leave-dh3-out probe (docs/results/dh3_ceiling.md, section 18): does a model that never sees
dh3 read dh3 better with more objects of the other hands? Trained on allegro, inspire and
parallel trials of ``data/scorer/v2/train`` (rendered clouds as served) from a random
``FRACTION`` of its objects (all trials of a chosen object, every hand), tested on dh3
validation. Recipe: object context, natural label weights, 2 mm coordinate noise, up to
30 % of the contacts dropped, random reflections (the suite's leave-one-hand-out setting),
AdamW lr 3e-3, cosine, 40 epochs / FRACTION (the same gradient steps at every fraction).
Validation only. From the repository root:
``python docs/results/loho_dh3_learning_curve_probe.py FRACTION [SEED]``; results are added
to ``loho_dh3_learning_curve_probe.json``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

import services.scorer.train as train_lib
from services.scorer.model import ModelConfig

sys.path.insert(0, str(Path(__file__).parent))
from dh3_ceiling_mesh_probe import ordered_records, store_result  # the probes' shared helpers

TRAIN_ROOT = Path("data/scorer/v2/train")
HANDS = ["allegro", "inspire", "parallel"]
FULL_EPOCHS = 40


def trial_objects(root: Path, labels: np.ndarray) -> np.ndarray:
    """str [N]: each trial's object (kind and seed) in `cached_dataset`'s order (group by
    group), checked against that dataset's labels."""
    records = train_lib.load_records(root)
    ordered = ordered_records(records, labels, root / "hoi.npz")
    return np.array([f"{r['object_kind']}/{r['object_seed']}" for r in ordered])


def main(fraction: float, seed: int = 0) -> None:
    if not 0 < fraction <= 1:
        raise SystemExit(f"FRACTION must be in (0, 1], not {fraction}")
    ds = train_lib.cached_dataset(TRAIN_ROOT)
    val = train_lib.cached_dataset(Path("data/scorer/v2/validation"))
    dh3_val = val.subset(val.hands == "dh3")
    objects = trial_objects(TRAIN_ROOT, ds.labels)
    others = np.isin(ds.hands, HANDS)
    names = np.unique(objects[others])
    chosen = np.random.default_rng(seed).permutation(names)[:max(1, round(fraction * len(names)))]
    part = ds.subset(others & np.isin(objects, chosen))
    epochs = round(FULL_EPOCHS / fraction)
    torch.set_num_threads(1)
    card = train_lib.train_with_card(
        part, HANDS, Path(f"/tmp/loho_dh3_learning_curve/fraction{fraction:g}_seed{seed}.pt"),
        ModelConfig(object_context=True), epochs=epochs, lr=3e-3,
        evals={"validation_dh3": dh3_val}, provenance={"objects": len(chosen)},
        coord_sigma_m=0.002, contact_dropout=0.3, mirror=True, label_weights="natural",
        seed=seed)
    result = {"fraction": fraction, "seed": seed, "objects": len(chosen),
              "of_objects": len(names), "trials": len(part), "epochs": epochs,
              "training_seconds": card["training_seconds"],
              "validation_dh3": card["eval"]["validation_dh3"]["dh3"],
              "train_fit": card["eval"]["train_fit"]}
    store_result(__file__, f"fraction {fraction:g}, seed {seed}", result)


if __name__ == "__main__":
    main(*(float(a) if i == 0 else int(a) for i, a in enumerate(sys.argv[1:3])))
