"""Train the grounding network on `sim_harness.grounding_data` shards.

    python -m services.perception.grounding_train --epochs 40

Training split for fitting, validation split for the figures on the model card; held-out
objects are never read.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from services.perception.grounding import (
    CATEGORIES,
    PARTS,
    POINTS_PER_INSTANCE,
    SERVED_WEIGHTS,
    GroundingNet,
    save_model,
)


def augment(feats: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Flip the arbitrary x sign and mirror y, scale 0.9-1.1, 1 mm and 0.02 normal noise."""
    x = feats.copy()
    for axis in (0, 1):
        if rng.random() < 0.5:
            x[:, axis] *= -1
            x[:, 3 + axis] *= -1
    scale = rng.uniform(0.9, 1.1)
    x[:, :3] *= scale
    x[:, 6] *= scale
    x[:, 10] *= scale  # the neighbourhood's spread; the other shape features are ratios
    x[:, :3] += rng.normal(0.0, 0.001, (len(x), 3))
    x[:, 3:6] += rng.normal(0.0, 0.02, (len(x), 3))
    return x


def batch(records: list[dict], picks: np.ndarray, rng: np.random.Generator, train: bool,
          ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    xs, cats, parts = [], [], []
    for k in picks:
        r = records[k]
        n = len(r["features"])
        idx = rng.choice(n, POINTS_PER_INSTANCE, replace=n < POINTS_PER_INSTANCE)
        f = r["features"][idx]
        xs.append(augment(f, rng) if train else f)
        cats.append(r["category"])
        parts.append(r["part"][idx])
    return (torch.from_numpy(np.stack(xs).astype(np.float32)), torch.tensor(cats),
            torch.from_numpy(np.stack(parts)))


def evaluate(model: GroundingNet, records: list[dict], seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    model.eval()
    cat_hit, part_hit, part_n = 0, 0, 0
    inter, union = np.zeros(len(PARTS)), np.zeros(len(PARTS))
    confusion = np.zeros((len(CATEGORIES), len(CATEGORIES)), np.int64)
    with torch.no_grad():
        for lo in range(0, len(records), 64):
            picks = np.arange(lo, min(lo + 64, len(records)))
            x, c, p = batch(records, picks, rng, train=False)
            cl, pl = model(x)
            pred_c = cl.argmax(dim=1)
            cat_hit += int((pred_c == c).sum())
            np.add.at(confusion, (c.numpy(), pred_c.numpy()), 1)
            pred_p = pl.argmax(dim=2)
            ok = p >= 0
            part_hit += int((pred_p[ok] == p[ok]).sum())
            part_n += int(ok.sum())
            for j in range(len(PARTS)):
                a, b = (pred_p == j) & ok, (p == j)
                inter[j] += int((a & b).sum())
                union[j] += int((a | b).sum())
    present = union > 0
    return {"instances": len(records), "category_accuracy": cat_hit / max(len(records), 1),
            "part_point_accuracy": part_hit / max(part_n, 1),
            "part_iou": {PARTS[j]: float(inter[j] / union[j]) for j in np.flatnonzero(present)},
            "part_miou": float((inter[present] / union[present]).mean()) if present.any() else 0,
            "category_confusion": confusion.tolist()}


def train(train_records: list[dict], epochs: int, width: int = 64, batch_size: int = 32,
          lr: float = 1e-3, seed: int = 0) -> GroundingNet:
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    model = GroundingNet(width)
    opt = torch.optim.AdamW(model.parameters(), lr=lr, weight_decay=1e-4)
    steps = epochs * max(1, len(train_records) // batch_size)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, steps)
    ce_cat, ce_part = nn.CrossEntropyLoss(), nn.CrossEntropyLoss(ignore_index=-1)
    step, start = 0, time.time()
    for epoch in range(epochs):
        model.train()
        order = rng.permutation(len(train_records))
        total = 0.0
        for lo in range(0, len(order) - batch_size + 1, batch_size):
            x, c, p = batch(train_records, order[lo:lo + batch_size], rng, train=True)
            cl, pl = model(x)
            loss = ce_cat(cl, c) + ce_part(pl.reshape(-1, len(PARTS)), p.reshape(-1))
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            step += 1
            total += loss.item()
        print(f"epoch {epoch + 1}/{epochs}: loss {total / max(1, len(order) // batch_size):.3f}"
              f" ({time.time() - start:.0f} s)", flush=True)
    model.eval()
    return model


def main(argv: list[str] | None = None) -> int:
    from sim_harness.grounding_data import ROOT, load_shards

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, default=40)
    parser.add_argument("--width", type=int, default=64)
    parser.add_argument("--root", default=str(ROOT))
    parser.add_argument("--out", default=str(SERVED_WEIGHTS))
    parser.add_argument("--evaluate", choices=["validation", "heldout"], default=None,
                        help="no training: the figures of the model at --out on a split's "
                             "shards, written to docs/results/grounding_<split>.json")
    args = parser.parse_args(argv)
    torch.set_num_threads(2)
    if args.evaluate:
        import json

        from services.perception.grounding import load_model

        records = load_shards(args.evaluate, Path(args.root))
        if not records:
            raise SystemExit(f"no {args.evaluate} shards under {args.root}")
        figures = evaluate(load_model(Path(args.out)), records)
        out = Path(f"docs/results/grounding_{args.evaluate}.json")
        out.write_text(json.dumps({"model": args.out, "split": args.evaluate,
                                   "scenes": len({r["seed"] for r in records}),
                                   "command": " ".join(["python -m services.perception."
                                                        "grounding_train", *sys.argv[1:]]),
                                   **figures}, indent=1) + "\n")
        print(f"{args.evaluate}: category {figures['category_accuracy']:.1%}, part points "
              f"{figures['part_point_accuracy']:.1%}, part mIoU {figures['part_miou']:.3f} "
              f"({len(records)} instances) -> {out}")
        return 0
    train_records = load_shards("train", Path(args.root))
    val_records = load_shards("validation", Path(args.root))
    if not train_records:
        raise SystemExit(f"no training shards under {args.root}/train; run "
                         "`python -m sim_harness.grounding_data --split train --scenes 600`")
    print(f"{len(train_records)} training instances, {len(val_records)} validation", flush=True)
    model = train(train_records, args.epochs, args.width)
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    if subprocess.run(["git", "status", "--porcelain"], capture_output=True,
                      text=True).stdout.strip():
        commit += "-dirty"
    card = {"model": "GroundingNet", "width": args.width, "epochs": args.epochs,
            "commit": commit, "command": " ".join(["python -m services.perception."
                                                   "grounding_train", *sys.argv[1:]]),
            "train": {"instances": len(train_records),
                      "scenes": len({r["seed"] for r in train_records}),
                      "per_category": {c: sum(r["category"] == i for r in train_records)
                                       for i, c in enumerate(CATEGORIES)}},
            "validation": evaluate(model, val_records) if val_records else None,
            "categories": list(CATEGORIES), "parts": list(PARTS)}
    save_model(model, Path(args.out), card)
    v = card["validation"]
    if v:
        print(f"validation: category {v['category_accuracy']:.1%}, part points "
              f"{v['part_point_accuracy']:.1%}, part mIoU {v['part_miou']:.3f}", flush=True)
    print(f"wrote {args.out}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
