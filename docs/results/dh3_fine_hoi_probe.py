"""dh3-only probe (docs/results/dh3_ceiling.md, section 10): does an HOI sampled finer than the
served one (hand surface 6 mm, object 3 mm) let the decision model read dh3 grasps closer to
the 1 mm ideal of section 9?

The section 1 mesh recipe (`scorer train --hands dh3 --epochs 40 --object-context
--label-weights natural --coord-noise-m 0.0005 --contact-dropout 0.3`, complete mesh surface
in training and validation) with dh3's hand surface sampled every ``hand_mm`` and the object
surface every ``object_mm``. Validation only. From the repository root:
``python docs/results/dh3_fine_hoi_probe.py HAND_MM OBJECT_MM [MAX_CONTACTS]`` (e.g.
``2 1.5``; section 11: ``2 3 192``, all contacts embedded and pooled, 64 of them attention
keys, when MAX_CONTACTS is above 64).
"""

from __future__ import annotations

import json
import re
import sys
from functools import partial
from pathlib import Path

import torch

import services.hands.registry as registry
import services.scorer.train as train_lib
from services.hands.model import model_from_text
from services.scorer.hoi import extract_hoi
from services.scorer.model import ModelConfig

sys.path.insert(0, str(Path(__file__).parent))
from dh3_ceiling_mesh_probe import ROOTS, dh3_dataset  # section 1's loader

COORD_SIGMA_M, CONTACT_DROPOUT = 0.0005, 0.3  # section 1's finest recipe


def fine_dh3(hand_mm: float):
    """dh3 as built in, its surface sampled every ``hand_mm`` (spec.surface_spacing_m)."""
    d = registry.hand_dir("dh3")
    spec = re.sub(r"(?m)^surface_spacing_m:.*$", f"surface_spacing_m: {hand_mm / 1000:g}",
                  (d / "spec.yaml").read_text())
    hand = model_from_text((d / "hand.urdf").read_text(), spec, d, with_tables=False)
    # the lookup tables (grasp frames per type and width) are the built-in ones the trials
    # were made with; the surface spacing plays no part in them
    hand.tables = registry.load_hand("dh3").tables
    return hand


def main(hand_mm: float, object_mm: float, max_contacts: int = 64) -> None:
    hand = fine_dh3(hand_mm)
    print(f"dh3 surface points: {len(hand.surface_xyz_link)} at {hand_mm:g} mm", file=sys.stderr)
    # build_dataset takes the hand by name and the object spacing from the module (the
    # cloud workers are forked after this, so they see it too)
    registry.load_hand = lambda name, with_tables=True: hand
    train_lib.OBJECT_SPACING_M = object_mm / 1000
    train_lib.OBJECT_SAMPLES_MAX = 1 << 17
    train_lib.extract_hoi = partial(extract_hoi, max_contacts=max_contacts)
    out = Path(f"/tmp/dh3_fine_hoi_{hand_mm:g}_{object_mm:g}_{max_contacts}")
    out.mkdir(parents=True, exist_ok=True)
    train = dh3_dataset(ROOTS, out / "train.npz", "mesh")
    val = dh3_dataset(["data/scorer/v2/validation"], out / "validation.npz", "mesh")
    print(f"mean contacts per dh3 trial: train {train.counts.mean():.0f}", file=sys.stderr)
    torch.set_num_threads(1)
    card = train_lib.train_with_card(
        train, ["dh3"], out / "model.pt", ModelConfig(
            object_context=True, max_contacts=max_contacts,
            attention_keys=64 if max_contacts > 64 else None), epochs=40, lr=3e-3,
        evals={"validation": val}, provenance={"hand_spacing_m": hand_mm / 1000,
                                               "object_spacing_m": object_mm / 1000},
        coord_sigma_m=COORD_SIGMA_M, contact_dropout=CONTACT_DROPOUT, label_weights="natural")
    result = {"hand_mm": hand_mm, "object_mm": object_mm, "max_contacts": max_contacts,
              "mean_contacts_train": float(train.counts.mean()),
              "training_seconds": card.get("training_seconds"),
              **{name: rows["dh3"] for name, rows in card["eval"].items()}}
    print(json.dumps(result))
    path = Path(__file__).with_suffix(".json")
    stored = json.loads(path.read_text()) if path.exists() else {}
    key = f"hand {hand_mm:g} mm, object {object_mm:g} mm"
    stored[key if max_contacts == 64 else f"{key}, {max_contacts} contacts"] = result
    path.write_text(json.dumps(stored, indent=1) + "\n")


if __name__ == "__main__":
    main(float(sys.argv[1]), float(sys.argv[2]), *(int(a) for a in sys.argv[3:4]))
