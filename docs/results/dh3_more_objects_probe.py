"""dh3-only probe (docs/results/dh3_ceiling.md, section 17): section 16's full-data recipe on
section 1's dh3 trials plus the first ``SHARDS`` shards (one new training-split object each)
of ``data/scorer/v2/train_dh3_seed4``. Checkpoint 1 takes 1,066 of them (twice the objects).
Validation only. From the repository root:
``python docs/results/dh3_more_objects_probe.py SHARDS [SEED]``; results are added to
``dh3_more_objects_probe.json``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import torch

import services.scorer.train as train_lib
from services.scorer.model import ModelConfig

sys.path.insert(0, str(Path(__file__).parent))
from dh3_ceiling_mesh_probe import ROOTS, dh3_dataset, store_result  # section 1's loader
from dh3_outcome_heads_probe import CACHE  # section 13's rendered cache

NEW_ROOT = Path("data/scorer/v2/train_dh3_seed4")


def new_trials(shards: int) -> train_lib.HoiDataset:
    """The HOI (rendered clouds) of the first ``shards`` dh3 shards of NEW_ROOT, cached."""
    paths = sorted((NEW_ROOT / "dh3").glob("shard_*.jsonl"))[:shards]
    if len(paths) < shards:
        raise SystemExit(f"{NEW_ROOT} has {len(paths)} dh3 shards, not the {shards} asked")
    cache = CACHE / f"seed4_first{shards}.npz"
    if cache.is_file():
        return train_lib.load_dataset(cache)
    records = [json.loads(line) for p in paths for line in p.read_text().splitlines()
               if line.strip()]
    ds = train_lib.build_dataset(records, source="rendered")
    train_lib.save_dataset(ds, cache)
    return ds


def main(shards: int, seed: int = 0) -> None:
    old = dh3_dataset(ROOTS, CACHE / "train.npz", "rendered")
    val = dh3_dataset(["data/scorer/v2/validation"], CACHE / "validation.npz", "rendered")
    new = new_trials(shards)
    train = train_lib.concat_datasets([old, new])
    torch.set_num_threads(1)
    card = train_lib.train_with_card(
        train, ["dh3"], Path(f"/tmp/dh3_more_objects/shards{shards}_seed{seed}.pt"),
        ModelConfig(object_context=True), epochs=40, lr=3e-3, evals={"validation": val},
        provenance={"new_shards": shards}, coord_sigma_m=0.002, contact_dropout=0.3,
        label_weights="natural", seed=seed)
    result = {"new_shards": shards, "seed": seed, "trials": len(train),
              "new_trials": len(new), "training_seconds": card["training_seconds"],
              **{name: rows["dh3"] for name, rows in card["eval"].items()}}
    store_result(__file__, f"{shards} new shards, seed {seed}", result)


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
