"""dh3-only probe (docs/results/dh3_ceiling.md, section 13): does training the decision model on
each trial's graded outcomes as well as its label (`ModelConfig.outcome_heads`,
`train.OUTCOME_THRESHOLDS`) let it read dh3 grasps better?

Section 1's rendered recipe (`scorer train --hands dh3 --epochs 40 --object-context
--label-weights natural --coord-noise-m 0.002 --contact-dropout 0.3`, rendered clouds as
served), once with the extra heads (``outcomes``) and once without (``plain``), the same seed,
trials and clouds. Validation only. From the repository root:
``python docs/results/dh3_outcome_heads_probe.py outcomes|plain [SEED]`` (about 10 min on one
core; the two can run side by side). Results go to ``dh3_outcome_heads_probe.json``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

import services.scorer.train as train_lib
from services.scorer.model import ModelConfig

sys.path.insert(0, str(Path(__file__).parent))
from dh3_ceiling_mesh_probe import (  # section 1's loader
    ROOTS,
    dh3_dataset,
    ordered_records,
    store_result,
)

CACHE = Path("/tmp/dh3_probe_rendered")  # section 1's rendered cache


def dataset_outcomes(roots: list[str], labels: np.ndarray) -> np.ndarray:
    """The graded outcomes of ``roots``' dh3 trials in the order `dh3_dataset` builds them
    (`build_dataset`: group by group), checked against that dataset's labels."""
    records = [r for root in roots for r in train_lib.load_records(Path(root))
               if r["hand"] == "dh3"]
    return train_lib.outcome_labels(ordered_records(records, labels, CACHE))


def main(variant: str, seed: int = 0) -> None:
    if variant not in ("outcomes", "plain"):
        raise SystemExit(f"variant '{variant}': expected outcomes or plain")
    CACHE.mkdir(parents=True, exist_ok=True)
    train = dh3_dataset(ROOTS, CACHE / "train.npz", "rendered")
    val = dh3_dataset(["data/scorer/v2/validation"], CACHE / "validation.npz", "rendered")
    heads = len(train_lib.OUTCOME_THRESHOLDS) if variant == "outcomes" else 0
    outcomes = dataset_outcomes(ROOTS, train.labels) if heads else None
    torch.set_num_threads(1)
    out = Path(f"/tmp/dh3_outcome_heads/{variant}_seed{seed}.pt")
    card = train_lib.train_with_card(
        train, ["dh3"], out, ModelConfig(object_context=True, outcome_heads=heads), epochs=40,
        lr=3e-3, evals={"validation": val}, provenance={}, coord_sigma_m=0.002,
        contact_dropout=0.3, label_weights="natural", seed=seed, outcomes=outcomes)
    result = {"variant": variant, "seed": seed, "outcome_heads": heads,
              # (translation m, rotation deg); null: no bound (strict JSON has no Infinity)
              "thresholds": [[None if b == float("inf") else b for b in t]
                             for t in train_lib.OUTCOME_THRESHOLDS] if heads else [],
              "training_seconds": card["training_seconds"],
              **{name: rows["dh3"] for name, rows in card["eval"].items()}}
    store_result(__file__, f"{variant}, seed {seed}", result)


if __name__ == "__main__":
    args = sys.argv[1:]
    main(args[0] if args else "outcomes", *(int(a) for a in args[1:2]))
