"""Training data for the grounding network: perceived instances of simulated scenes with the
simulator's object kinds and part labels lifted onto the perceived points.

Ground truth (segmentation and part masks) only labels the data; the network reads perceived
clouds exactly as served. Scenes come from one split; shards of ``SCENES_PER_SHARD`` scenes are
written atomically and skipped when present, so a killed run resumes where it stopped.

    python -m sim_harness.grounding_data --split train --scenes 400 --workers 2
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from services.perception.core import PerceptionOptions, perceive
from services.perception.grounding import (
    CATEGORIES,
    PARTS,
    SUPPORT_POINTS,
    base_features,
    with_shape_features,
)
from services.perception.instances import lift_masks
from services.perception.views import RgbdView
from sim_harness.cameras import render
from sim_harness.objects import RANDOM_URDF
from sim_harness.scenes import GeneratorSettings, SceneGenerator, load_scene_world

SCENES_PER_SHARD = 10
ROOT = Path("data/grounding")
# Scene seeds of this data (train and validation both draw from 0-999,999 with their own
# objects; held-out scenes, for the final report only, from 1,000,000 up); offset from the
# clutter benchmark's seeds.
FIRST_SEED = {"train": 500_000, "validation": 500_000, "heldout": 1_500_000}
LEVELS = ("loose", "random", "dense")
MIN_PURITY = 0.8  # an instance whose points are mostly one object is labelled with it
MAX_POINTS_KEPT = SUPPORT_POINTS  # stored per instance: the density shape features assume


def scene_records(split: str, seed: int) -> list[dict[str, np.ndarray]]:
    level = LEVELS[seed % len(LEVELS)]
    generator = SceneGenerator(split, settings=GeneratorSettings(procedural_fraction=0.8))
    scene = generator.generate(level, seed)
    world = load_scene_world(scene)
    try:
        frames = [render(world.client_id, c) for c in scene.cameras]
        bodies = list(world.object_ids)
        body_code = {b: k + 1 for k, b in enumerate(bodies)}
        views, body_views, part_views = [], [], []
        for f in frames:
            depth = np.where(f.depth_m > 0, f.depth_m, np.nan).astype(np.float32)
            base = dict(rgb=f.rgb, depth_m=depth, K=f.camera.intrinsics.K,
                        T_world_camera=f.camera.T_world_camera)
            views.append(RgbdView(**base))
            body_mask = np.zeros(f.body_id.shape, np.uint16)
            for b, code in body_code.items():
                body_mask[f.body_id == b] = code
            part_mask = np.where(body_mask > 0, world.part_labels(f) + 1, 0).astype(np.uint16)
            body_views.append(RgbdView(**base, instance_mask=body_mask))
            part_views.append(RgbdView(**base, instance_mask=part_mask))
        seen = perceive(views, None, PerceptionOptions(compute_descriptors=False))
        pts = seen.cloud.points_m.astype(np.float64)
        gt_body = lift_masks(pts, body_views)
        gt_part = lift_masks(pts, part_views)  # 1 + index into that object's part_names
        out = []
        for inst in seen.instances:
            rows = np.flatnonzero(seen.instance_ids == inst.instance_id)
            codes, counts = np.unique(gt_body[rows], return_counts=True)
            best = int(np.argmax(counts))
            if codes[best] == 0 or counts[best] < MIN_PURITY * len(rows) or len(rows) < 40:
                continue
            body = bodies[int(codes[best]) - 1]
            loaded = world.objects[body]
            kind = loaded.spec.kind
            category = CATEGORIES.index("other" if kind == RANDOM_URDF else kind)
            part = np.full(len(rows), -1, np.int64)  # -1 = no part label (not this object)
            if kind != RANDOM_URDF:
                names = loaded.part_names
                own = gt_body[rows] == codes[best]
                index = gt_part[rows] - 1
                ok = own & (index >= 0)
                mapped = np.array([PARTS.index(n) for n in names], np.int64)
                part[ok] = mapped[np.clip(index[ok], 0, len(names) - 1)]
            feats = base_features(pts[rows], seen.cloud.normals[rows].astype(np.float64),
                                  seen.table_z_m)
            keep = np.random.default_rng([seed, inst.instance_id]).permutation(
                len(rows))[:MAX_POINTS_KEPT]  # the frame is of every point; storage of some
            feats, part = feats[keep], part[keep]
            out.append({"features": feats, "category": np.int64(category), "part": part,
                        "seed": np.int64(seed)})
        return out
    finally:
        world.close()


def write_shard(split: str, shard: int, root: Path,
                scenes_per_shard: int = SCENES_PER_SHARD) -> tuple[int, int]:
    """(shard, instances written), or (shard, -1) when the shard is already on disk."""
    path = root / split / f"shard_{shard:05d}.npz"
    if path.exists():
        return shard, -1
    path.parent.mkdir(parents=True, exist_ok=True)
    records = []
    first = FIRST_SEED[split]
    for seed in range(first + shard * scenes_per_shard, first + (shard + 1) * scenes_per_shard):
        records += scene_records(split, seed)
    counts = np.array([len(r["features"]) for r in records], np.int64)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(
        tmp, features=np.concatenate([r["features"] for r in records]).astype(np.float32),
        part=np.concatenate([r["part"] for r in records]).astype(np.int8),
        category=np.array([r["category"] for r in records], np.int8), counts=counts,
        seed=np.array([r["seed"] for r in records], np.int64))
    os.replace(tmp, path)
    return shard, len(records)


def load_shards(split: str, root: Path = ROOT) -> list[dict[str, np.ndarray]]:
    """Every instance of a split's shards: features [n, F], category, part [n]."""
    out = []
    for path in sorted((root / split).glob("shard_*.npz")):
        if path.name.endswith(".tmp.npz"):
            continue
        with np.load(path, allow_pickle=False) as z:
            starts = np.concatenate([[0], np.cumsum(z["counts"])])
            for k in range(len(z["counts"])):
                lo, hi = starts[k], starts[k + 1]
                # stored: base features of <= SUPPORT_POINTS points; shape features from them
                out.append({"features": with_shape_features(z["features"][lo:hi]),
                            "category": int(z["category"][k]),
                            "part": z["part"][lo:hi].astype(np.int64),
                            "seed": int(z["seed"][k])})
    return out


def _work(job: tuple[str, int, str]) -> tuple[int, int]:
    split, shard, root = job
    return write_shard(split, shard, Path(root))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", required=True, choices=["train", "validation", "heldout"],
                        help="heldout: for `grounding_train --evaluate heldout` only")
    parser.add_argument("--scenes", type=int, required=True)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--root", default=str(ROOT))
    args = parser.parse_args(argv)
    if args.scenes < SCENES_PER_SHARD:
        raise SystemExit(f"--scenes must be at least {SCENES_PER_SHARD}")
    (Path(args.root) / args.split).mkdir(parents=True, exist_ok=True)
    shards = args.scenes // SCENES_PER_SHARD
    jobs = [(args.split, s, args.root) for s in range(shards)]
    start, done, made = time.time(), 0, 0
    with get_context("spawn").Pool(args.workers) as pool:
        for shard, n in pool.imap_unordered(_work, jobs):
            done += 1
            made += max(n, 0)
            rate = done * SCENES_PER_SHARD / max(time.time() - start, 1e-9)
            print(f"grounding data {args.split}: shard {shard} "
                  f"({'kept' if n < 0 else f'{n} instances'}); {done}/{shards} shards, "
                  f"{rate:.2f} scenes/s", flush=True)
    print(f"done: {made} new instances in {time.time() - start:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
