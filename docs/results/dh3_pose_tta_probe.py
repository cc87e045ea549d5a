"""H's beta averaged over rigidly jittered hand poses (dh3_ceiling.md, section 22).

Every validation trial's HOI recomputed with the hand base moved d mm and turned d degrees
in the directions of `replay_outcomes` seeds 1..8 (`datagen.jittered_bases`), for d = 1, 2,
3; H's beta averaged over the 8 poses, against the recorded labels. For dh3 at 3 mm, H's
beta at each jittered pose is also scored against section 8's replay label at that very
pose (`dh3_neighbourhood_probe.json`). Validation only. From the repository root:

    python docs/results/dh3_pose_tta_probe.py      # writes dh3_pose_tta_probe.json
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

from services.scorer.datagen import jittered_bases
from services.scorer.model import load_model
from services.scorer.train import (
    build_dataset,
    load_records,
    predict,
    record_groups,
    roc_auc,
)

ROOT = Path("data/scorer/v2/validation")
WEIGHTS = Path("data/scorer/models/decision_model.pt")
REPLAYS = Path(__file__).with_name("dh3_neighbourhood_probe.json")
OUT = Path(__file__).with_suffix(".json")
SEEDS = range(1, 9)
JITTERS_MM = (1, 2, 3)


def jittered(records: list[dict], jitter_mm: float, seed: int) -> list[dict]:
    """The records with each object's hand bases moved as replay ``seed`` moved them."""
    out = list(records)
    for idx in record_groups(records).values():
        group = [records[i] for i in idx]
        for i, T in zip(idx, jittered_bases(group, jitter_mm / 1000, jitter_mm, seed),
                        strict=True):
            out[i] = {**records[i], "T_world_base": T.tolist()}
    return out


def scored(model: torch.nn.Module, records: list[dict]) -> tuple[np.ndarray, np.ndarray,
                                                                  np.ndarray]:
    ds = build_dataset(records, closing=model.config.closing)
    beta = predict(model, ds.features, ds.mask, ds.up_grasp, ds.object_grasp, ds.counts)
    return np.asarray(beta, np.float64), ds.labels.astype(np.float64), ds.hands


def rows(beta: np.ndarray, labels: np.ndarray, hands: np.ndarray) -> dict[str, dict]:
    return {h: {"trials": int((hands == h).sum()),
                "accuracy": float(np.mean((beta[hands == h] > 0.5) == (labels[hands == h] > 0.5))),
                "auc": roc_auc(beta[hands == h], labels[hands == h])}
            for h in sorted(set(hands.tolist()))}


def main() -> None:
    torch.set_num_threads(2)
    model = load_model(WEIGHTS)
    records = load_records(ROOT)
    beta0, labels, hands = scored(model, records)
    result: dict = {"weights": str(WEIGHTS), "plain": rows(beta0, labels, hands), "mean_beta": {}}
    per_pose: dict[int, list[np.ndarray]] = {}
    for d in JITTERS_MM:
        betas = []
        for seed in SEEDS:
            t0 = time.monotonic()
            b, lab, hs = scored(model, jittered(records, d, seed))
            assert np.array_equal(lab, labels) and np.array_equal(hs, hands)
            betas.append(b)
            print(f"{d} mm seed {seed}: {time.monotonic() - t0:.0f} s", file=sys.stderr)
        per_pose[d] = betas
        result["mean_beta"][f"{d}mm"] = rows(np.mean(betas, axis=0), labels, hands)
        result.setdefault("each_pose_mean_accuracy", {})[f"{d}mm"] = {
            h: float(np.mean([r[h]["accuracy"] for r in (rows(b, labels, hands) for b in betas)]))
            for h in result["plain"]}
    # dh3 at 3 mm: H at each jittered pose against the replay label at that pose
    replays = json.loads(REPLAYS.read_text())["replays"]
    dh3 = hands == "dh3"
    replay_labels = np.array([[row[0] for row in replays[str(s)]] for s in SEEDS]) > 0.5
    beta_at_pose = np.array([b[dh3] for b in per_pose[3]])
    correct = (beta_at_pose > 0.5) == replay_labels
    result["dh3_at_replayed_poses_3mm"] = {
        "trials": int(correct.size),
        "accuracy": float(correct.mean()),
        "accuracy_per_seed": [float(c.mean()) for c in correct],
        "auc": roc_auc(beta_at_pose.ravel(), replay_labels.ravel().astype(float)),
        "recorded_pose_accuracy": result["plain"]["dh3"]["accuracy"],
    }
    OUT.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
