"""dh3-only probe (docs/results/dh3_ceiling.md): does the complete object surface instead of
the rendered cloud let the decision model fit or generalise better on dh3?

Same recipe as the capacity probe (`scorer train --hands dh3 --epochs 40 --object-context
--label-weights natural --coord-noise-m 0.002 --contact-dropout 0.3`), on the dh3 trials of
the three single-object training roots; the training and validation HOI are computed against
``object_cloud(..., source="mesh")``. Run from the repository root:
``python docs/results/dh3_ceiling_mesh_probe.py [mesh|rendered] [noise_m] [contact_dropout]``
(defaults 0.002 and 0.3, the served recipe's).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import torch

import services.scorer.train as train_lib
from services.scorer.model import ModelConfig

ROOTS = ["data/scorer/v2/train", "data/scorer/v2/train_rendered",
         "data/scorer/v2/train_dh3_seed3"]


def dh3_dataset(roots: list[str], cache: Path, source: str = train_lib.OBJECT_CLOUD,
                closing: bool = False) -> train_lib.HoiDataset:
    """The dh3 trials of ``roots`` (HOI against ``source`` clouds, with the closing channels
    when asked), cached in ``cache``."""
    if cache.is_file():
        return train_lib.load_dataset(cache)
    records = [r for root in roots for r in train_lib.load_records(Path(root))
               if r["hand"] == "dh3"]
    ds = train_lib.build_dataset(records, source=source, closing=closing)
    train_lib.save_dataset(ds, cache)
    return ds


def ordered_records(records: list[dict], labels: np.ndarray, cache: Path) -> list[dict]:
    """``records`` in the order `build_dataset` lays out their trials (group by group), checked
    against the labels of the dataset cached in ``cache`` (SystemExit naming it if stale)."""
    ordered = [records[i] for idx in train_lib.record_groups(records).values() for i in idx]
    if not np.array_equal(np.array([r["label"] for r in ordered], np.float32), labels):
        raise SystemExit(f"the cached dataset's trials are not these records: delete {cache} "
                         "and run again")
    return ordered


def store_result(script: str, key: str, result: dict) -> None:
    """Print ``result`` and keep it under ``key`` in the probe's JSON beside ``script``."""
    print(json.dumps(result))
    path = Path(script).with_suffix(".json")
    stored = json.loads(path.read_text()) if path.exists() else {}
    stored[key] = result
    path.write_text(json.dumps(stored, indent=1) + "\n")


def main(variant: str, coord_sigma_m: float = 0.002, contact_dropout: float = 0.3) -> None:
    if variant not in ("mesh", "rendered"):
        raise SystemExit(f"variant '{variant}': expected mesh or rendered")
    out = Path(f"/tmp/dh3_probe_{variant}")
    out.mkdir(parents=True, exist_ok=True)
    train = dh3_dataset(ROOTS, out / "train.npz", variant)
    val = dh3_dataset(["data/scorer/v2/validation"], out / "validation.npz", variant)
    torch.set_num_threads(1)
    card = train_lib.train_with_card(
        train, ["dh3"], out / f"model_noise{coord_sigma_m}_drop{contact_dropout}.pt",
        ModelConfig(object_context=True), epochs=40, lr=3e-3, evals={"validation": val},
        provenance={}, coord_sigma_m=coord_sigma_m, contact_dropout=contact_dropout,
        label_weights="natural")
    print(json.dumps({name: rows["dh3"] for name, rows in card["eval"].items()}))


if __name__ == "__main__":
    args = sys.argv[1:]
    main(args[0] if args else "mesh", *(float(a) for a in args[1:3]))
