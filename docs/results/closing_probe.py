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
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import torch

import services.scorer.train as train_lib
from services.hands.registry import load_hand
from services.scorer.hoi import extract_hoi, grasp_frames
from services.scorer.model import ModelConfig

ROOTS = ["data/scorer/v2/train", "data/scorer/v2/train_rendered",
         "data/scorer/v2/train_dh3_seed3"]
OUT = Path("/tmp/closing_probe")


def dataset(roots: list[str], cache: Path) -> train_lib.HoiDataset:
    """dh3 trials of ``roots`` with 15 channels per contact (the 12 of the HOI + closing)."""
    if cache.is_file():
        return train_lib.load_dataset(cache)
    records = [r for root in roots for r in train_lib.load_records(Path(root))
               if r["hand"] == "dh3"]
    groups = train_lib.record_groups(records)
    hand = load_hand("dh3")
    with ProcessPoolExecutor(2) as pool:
        clouds = list(pool.map(train_lib._group_cloud, [k[1:] for k in groups], chunksize=8))
    parts, order = [], []
    for idx, (pts, nrm) in zip(groups.values(), clouds, strict=True):
        q = np.array([records[i]["q_full"] for i in idx])
        q_pre = np.array([records[i]["q_preshape"] for i in idx])
        frames = grasp_frames(hand, [records[i]["grasp_type"] for i in idx],
                              np.array([records[i]["width_m"] for i in idx]))
        h = extract_hoi(hand, np.array([records[i]["T_world_base"] for i in idx]), q, frames,
                        pts, nrm, q_closing=q + (q - q_pre))
        parts.append(h)
        order.extend(idx)
    recs = [records[i] for i in order]
    ds = train_lib.HoiDataset(
        np.concatenate([np.concatenate([h.features, h.closing], axis=2) for h in parts]),
        np.concatenate([h.mask for h in parts]),
        np.array([r["label"] for r in recs], np.float32), np.array([r["hand"] for r in recs]),
        np.array([r.get("cgr_probability", np.nan) for r in recs], np.float32),
        np.concatenate([h.up_grasp for h in parts]),
        np.concatenate([h.object_grasp for h in parts]),
        np.concatenate([h.counts for h in parts]))
    train_lib.save_dataset(ds, cache)
    return ds


def main(variant: str) -> None:
    if variant not in ("closing", "plain"):
        raise SystemExit(f"variant '{variant}': expected closing or plain")
    OUT.mkdir(parents=True, exist_ok=True)
    train = dataset(ROOTS, OUT / "train.npz")
    val = dataset(["data/scorer/v2/validation"], OUT / "validation.npz")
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
