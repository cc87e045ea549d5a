"""dh3-only probe (docs/results/closing_probe.md): does telling the decision model where each
contact's hand point moves as the fingers squeeze (``ModelConfig.closing``) help it fit and
generalise on dh3? Same recipe as the capacity probe (`dh3_ceiling_mesh_probe.py`, rendered
clouds, 40 epochs) with 3 more channels per contact: the displacement (grasp frame) of the
contact's hand point from q_full to the harness's squeeze target q_full + (q_full -
q_preshape). Run from the repository root: ``python docs/results/closing_probe.py
[closing|plain]``; the HOI is cached in /tmp/closing_probe/."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import torch

import services.scorer.train as train_lib
from services.scorer.model import ModelConfig

sys.path.insert(0, str(Path(__file__).parent))  # the capacity probe's dh3 data
from dh3_ceiling_mesh_probe import ROOTS, dh3_dataset

OUT = Path("/tmp/closing_probe")


def main(variant: str) -> None:
    if variant not in ("closing", "plain"):
        raise SystemExit(f"variant '{variant}': expected closing or plain")
    OUT.mkdir(parents=True, exist_ok=True)
    train = dh3_dataset(ROOTS, OUT / "train.npz", closing=True)
    val = dh3_dataset(["data/scorer/v2/validation"], OUT / "validation.npz", closing=True)
    if variant == "plain":  # the same trials and clouds, the 12 usual channels
        train.features, val.features = train.features[..., :12], val.features[..., :12]
    torch.set_num_threads(1)
    card = train_lib.train_with_card(
        train, ["dh3"], OUT / f"model_{variant}.pt",
        ModelConfig(object_context=True, closing=variant == "closing"), epochs=40, lr=3e-3,
        evals={"validation": val}, provenance={}, coord_sigma_m=0.002, contact_dropout=0.3,
        label_weights="natural")
    print(variant, json.dumps({name: rows["dh3"] for name, rows in card["eval"].items()}))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "closing")
