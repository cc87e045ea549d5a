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

import json
import sys
from pathlib import Path

import numpy as np
import torch

import services.scorer.train as train_lib
from services.scorer.model import ModelConfig

sys.path.insert(0, str(Path(__file__).parent))
from dh3_ceiling_mesh_probe import ROOTS, dh3_dataset  # section 1's loader

CACHE = Path("/tmp/dh3_probe_rendered")  # section 1's rendered cache


def dataset_outcomes(roots: list[str], labels: np.ndarray) -> np.ndarray:
    """The graded outcomes of ``roots``' dh3 trials in the order `dh3_dataset` builds them
    (`build_dataset`: group by group), checked against that dataset's labels."""
    records = [r for root in roots for r in train_lib.load_records(Path(root))
               if r["hand"] == "dh3"]
    order = [i for idx in train_lib.record_groups(records).values() for i in idx]
    ordered = [records[i] for i in order]
    if not np.array_equal(np.array([r["label"] for r in ordered], np.float32), labels):
        raise SystemExit("the cached dataset's trials are not these records: delete "
                         f"{CACHE} and run again")
    return train_lib.outcome_labels(ordered)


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
    print(json.dumps(result))
    path = Path(__file__).with_suffix(".json")
    stored = json.loads(path.read_text()) if path.exists() else {}
    stored[f"{variant}, seed {seed}"] = result
    path.write_text(json.dumps(stored, indent=1) + "\n")


if __name__ == "__main__":
    args = sys.argv[1:]
    main(args[0] if args else "outcomes", *(int(a) for a in args[1:2]))
