"""dh3-only probe (docs/results/dh3_ceiling.md, section 15): with no augmentation at all, can
the decision model fit dh3's own training trials from the HOI of the complete object surface?
If it can, the HOI tells the trials apart and what limits validation is generalisation; if
even then the fit stays below the 1 mm ideal (93.9 %), the HOI maps grasps with different
outcomes to inputs the model cannot tell apart.

Section 1's mesh recipe (dh3 only, 31,310 training trials, object context, natural label
weights, AdamW lr 3e-3, weight decay 0.05, cosine) with every augmentation off: no noise on
coordinates, normals or the object context, no contact dropout. Validation only. From the
repository root: ``python docs/results/dh3_memorization_probe.py DIM LAYERS EPOCHS``
(section 15: ``32 1 40`` and ``64 1 80``); results are added to ``dh3_memorization_probe.json``.
"""

from __future__ import annotations

import sys
from functools import partial
from pathlib import Path

import torch

import services.scorer.train as train_lib
from services.scorer.model import ModelConfig

sys.path.insert(0, str(Path(__file__).parent))
from dh3_ceiling_mesh_probe import ROOTS, dh3_dataset, store_result  # section 1's loader


def main(dim: int, layers: int, epochs: int) -> None:
    out = Path("/tmp/dh3_probe_mesh")  # section 1's cache: the same mesh HOI
    out.mkdir(parents=True, exist_ok=True)
    train = dh3_dataset(ROOTS, out / "train.npz", "mesh")
    val = dh3_dataset(["data/scorer/v2/validation"], out / "validation.npz", "mesh")
    # every augmentation off (train_model reads these at call time)
    train_lib.augment = partial(train_lib.augment, normal_sigma=0.0)
    train_lib.OBJECT_SIGMA_M = 0.0
    torch.set_num_threads(1)
    card = train_lib.train_with_card(
        train, ["dh3"], out / f"memorise_dim{dim}_layers{layers}_{epochs}ep.pt",
        ModelConfig(dim=dim, layers=layers, object_context=True), epochs=epochs, lr=3e-3,
        evals={"validation": val}, provenance={"augmentation_off": True},
        coord_sigma_m=0.0, contact_dropout=0.0, label_weights="natural")
    result = {"dim": dim, "layers": layers, "epochs": epochs,
              "training_seconds": card.get("training_seconds"),
              **{name: rows["dh3"] for name, rows in card["eval"].items()}}
    store_result(__file__, f"dim {dim}, {layers} layers, {epochs} epochs", result)


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:4]))
