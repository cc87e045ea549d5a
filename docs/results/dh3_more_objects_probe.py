"""dh3-only probe (docs/results/dh3_ceiling.md, sections 17 and 19): section 16's full-data
recipe on section 1's dh3 trials plus the first ``SHARDS`` shards of
``data/scorer/v2/train_dh3_seed4`` (one object each, drawn at random from the training split,
so some repeat). From the repository root, validation only:
``python docs/results/dh3_more_objects_probe.py SHARDS [SEED]`` (checkpoint 1: 1066);
``... fill [SEED] [THREADS]``: section 19's run, on every seed-4 shard and
``data/scorer/v2/train_dh3_urdf_fill`` as well; ``... kinds``: dh3 validation accuracy on
random_urdf and on procedural objects, per run. Results go to
``dh3_more_objects_probe.json``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

import services.scorer.train as train_lib
from services.scorer.datagen import parse_objects
from services.scorer.model import ModelConfig, load_model

sys.path.insert(0, str(Path(__file__).parent))
from dh3_ceiling_mesh_probe import (  # section 1's loader
    ROOTS,
    dh3_dataset,
    ordered_records,
    store_result,
)
from dh3_outcome_heads_probe import CACHE  # section 13's rendered cache

NEW_ROOT = Path("data/scorer/v2/train_dh3_seed4")
FILL_ROOT = Path("data/scorer/v2/train_dh3_urdf_fill")  # section 19


def shard_trials(paths: list[Path], cache: Path) -> train_lib.HoiDataset:
    """The HOI (rendered clouds) of the trials in ``paths``, cached in ``cache``."""
    if cache.is_file():
        return train_lib.load_dataset(cache)
    ds = train_lib.build_dataset(train_lib.read_shards(paths), source="rendered")
    train_lib.save_dataset(ds, cache)
    return ds


def new_shards(shards: int | None = None) -> list[Path]:
    return sorted((NEW_ROOT / "dh3").glob("shard_*.jsonl"))[:shards]


def new_trials(shards: int) -> train_lib.HoiDataset:
    """The HOI (rendered clouds) of the first ``shards`` dh3 shards of NEW_ROOT, cached."""
    paths = new_shards(shards)
    if len(paths) < shards:
        raise SystemExit(f"{NEW_ROOT} has {len(paths)} dh3 shards, not the {shards} asked")
    return shard_trials(paths, CACHE / f"seed4_first{shards}.npz")


def train_dh3(datasets: list[train_lib.HoiDataset], out: Path, seed: int, threads: int,
              provenance: dict) -> dict:
    """Section 16's full-data recipe on ``datasets``; its card."""
    val = dh3_dataset(["data/scorer/v2/validation"], CACHE / "validation.npz", "rendered")
    torch.set_num_threads(threads)
    return train_lib.train_with_card(
        train_lib.concat_datasets(datasets), ["dh3"], out, ModelConfig(object_context=True),
        epochs=40, lr=3e-3, evals={"validation": val}, provenance=provenance,
        coord_sigma_m=0.002, contact_dropout=0.3, label_weights="natural", seed=seed)


def main(shards: int, seed: int = 0) -> None:
    old = dh3_dataset(ROOTS, CACHE / "train.npz", "rendered")
    new = new_trials(shards)
    card = train_dh3([old, new], Path(f"/tmp/dh3_more_objects/shards{shards}_seed{seed}.pt"),
                     seed, 1, {"new_shards": shards})
    result = {"new_shards": shards, "seed": seed, "trials": len(old) + len(new),
              "new_trials": len(new), "training_seconds": card["training_seconds"],
              **{name: rows["dh3"] for name, rows in card["eval"].items()}}
    store_result(__file__, f"{shards} new shards, seed {seed}", result)


def fill(seed: int = 0, threads: int = 2) -> None:
    """Section 19: section 1's roots, every seed-4 shard and the random-URDF fill root."""
    paths = sorted((FILL_ROOT / "dh3").glob("shard_*.jsonl"))
    listed = len(parse_objects(f"@{FILL_ROOT / 'objects.txt'}"))
    if len(paths) < listed:
        raise SystemExit(f"{FILL_ROOT} has {len(paths)} of its {listed} shards: finish it first")
    seed4 = new_shards()
    parts = [dh3_dataset(ROOTS, CACHE / "train.npz", "rendered"), new_trials(1066),
             shard_trials(seed4[1066:], CACHE / f"seed4_from1066_to{len(seed4)}.npz"),
             shard_trials(paths, CACHE / f"urdf_fill_{len(paths)}.npz")]
    card = train_dh3(parts, Path(f"/tmp/dh3_more_objects/fill_seed{seed}.pt"), seed, threads,
                     {"seed4_shards": len(seed4), "fill_shards": len(paths)})
    result = {"seed4_shards": len(seed4), "fill_shards": len(paths), "seed": seed,
              "threads": threads, "trials": sum(len(d) for d in parts),
              "training_seconds": card["training_seconds"],
              **{name: rows["dh3"] for name, rows in card["eval"].items()}}
    store_result(__file__, f"fill, seed {seed}", result)


def distinct_objects(shards: int) -> dict[str, int]:
    """How many distinct (kind, seed) objects the first ``shards`` new shards hold, and how
    many of them section 1's roots do not."""
    def objects(records: list[dict]) -> set[tuple[str, int]]:
        return {(r["object_kind"], r["object_seed"]) for r in records if r["hand"] == "dh3"}
    new = objects(train_lib.read_shards(new_shards(shards)))
    old = objects([r for root in ROOTS for r in train_lib.load_records(Path(root))])
    return {"old": len(old), "new_shards": shards, "distinct": len(new),
            "not_in_old": len(new - old), "random_urdf_not_in_old":
            sum(k == "random_urdf" for k, _ in new - old)}


def kinds() -> None:
    """dh3 validation accuracy on random_urdf and on procedural objects, per run."""
    root = Path("data/scorer/v2/validation")
    val = dh3_dataset([str(root)], CACHE / "validation.npz", "rendered")
    records = ordered_records([r for r in train_lib.load_records(root) if r["hand"] == "dh3"],
                              val.labels, CACHE / "validation.npz")
    urdf = np.array([r["object_kind"] == "random_urdf" for r in records])
    runs = {"1,066 objects, seed 0": "/tmp/dh3_outcome_heads/plain_seed0.pt",
            "1,066 objects, seed 1": "/tmp/dh3_outcome_heads/plain_seed1.pt",
            "+1,066 new shards, seed 0": "/tmp/dh3_more_objects/shards1066_seed0.pt",
            "+1,210 new shards + fill, seed 0": "/tmp/dh3_more_objects/fill_seed0.pt"}
    result: dict = {"objects": distinct_objects(1066)}
    for name, weights in runs.items():
        if not Path(weights).is_file():
            continue
        model = load_model(Path(weights))
        beta = train_lib.predict(model, val.features, val.mask, val.up_grasp, val.object_grasp,
                                 val.counts)
        right = (beta > 0.5) == (val.labels > 0.5)
        result[name] = {kind: {"trials": int(sel.sum()), "accuracy": float(right[sel].mean())}
                        for kind, sel in (("random_urdf", urdf), ("procedural", ~urdf))}
    store_result(__file__, "by object kind", result)


if __name__ == "__main__":
    if sys.argv[1:2] == ["kinds"]:
        kinds()
        raise SystemExit
    if sys.argv[1:2] == ["fill"]:
        fill(*(int(a) for a in sys.argv[2:4]))
        raise SystemExit
    main(*(int(a) for a in sys.argv[1:3]))
