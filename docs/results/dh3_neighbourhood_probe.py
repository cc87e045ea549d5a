"""Are dh3's uncertain grasps coin tosses, or spread out? (dh3_ceiling.md, section 8.)

Every dh3 validation trial replayed ``REPLAYS`` times at the protocol's settings, each replay
in its own random direction (`replay_outcomes` seeds 1..REPLAYS), the hand base moved 3 mm and
turned 3 degrees. Per trial: the chance p that the grasp holds within that neighbourhood, the
majority of the replays as an ideal 3 mm scorer, and the served model's errors split by
whether the neighbourhood is settled (p = 0 or 1). Resumable: each finished seed is kept in
the JSON. Validation only. Run from the repository root:

    python docs/results/dh3_neighbourhood_probe.py            # replay, then report
    python docs/results/dh3_neighbourhood_probe.py --report   # report what is stored
"""

from __future__ import annotations

import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from services.scorer.datagen import replay_outcomes
from services.scorer.train import load_records, record_groups

ROOT = Path("data/scorer/v2/validation")
WEIGHTS = Path("data/scorer/models/decision_model.pt")
OUT = Path(__file__).with_suffix(".json")
HAND = "dh3"
REPLAYS = 8
JITTER_M, JITTER_DEG = 0.003, 3.0
TRANSLATION_LIMIT_M, ROTATION_LIMIT_DEG = 0.05, 30.0  # the protocol's success thresholds


def _outcomes(job: tuple[list[dict], int]) -> list[list[float]]:
    records, seed = job
    return [[o.label, o.translation_m, o.rotation_deg]
            for o in replay_outcomes(records, JITTER_M, JITTER_DEG, seed=seed)]


def replay(groups: list[list[dict]], stored: dict[str, list]) -> None:
    """Runs the seeds not yet in ``stored`` ({seed: [trial][label, translation_m,
    rotation_deg]}), saving after each."""
    with ProcessPoolExecutor(2) as pool:
        for seed in range(1, REPLAYS + 1):
            if str(seed) in stored:
                continue
            t0, rows = time.monotonic(), []
            for n, out in enumerate(pool.map(_outcomes, [(g, seed) for g in groups])):
                rows += out
                print(f"\r  seed {seed}/{REPLAYS}: objects {n + 1}/{len(groups)} "
                      f"{time.monotonic() - t0:5.0f} s", end="", file=sys.stderr, flush=True)
            print(file=sys.stderr)
            stored[str(seed)] = rows
            OUT.write_text(json.dumps({"hand": HAND, "split": ROOT.name, "jitter_m": JITTER_M,
                                       "jitter_deg": JITTER_DEG, "replays": stored}) + "\n")


def served_beta() -> np.ndarray:
    """H's beta on the dh3 validation trials, in `record_groups` order (the dataset's)."""
    import torch

    from services.scorer.model import load_model
    from services.scorer.train import cached_dataset, predict

    torch.set_num_threads(2)
    model = load_model(WEIGHTS)
    ds = cached_dataset(ROOT, model.config.closing)
    beta = predict(model, ds.features, ds.mask, ds.up_grasp, ds.object_grasp, ds.counts)
    return np.asarray(beta)[ds.hands == HAND]


def _majority_correct(labels: np.ndarray, recorded: np.ndarray) -> np.ndarray:
    """Per trial, whether the majority of the replays ([R, N] bool) gives the recorded label;
    ties count half."""
    held, r = labels.sum(axis=0), len(labels)
    return np.where(2 * held == r, 0.5, (2 * held > r) == (recorded > 0.5))


def _majority_accuracy(labels: np.ndarray, recorded: np.ndarray) -> float:
    return float(_majority_correct(labels, recorded).mean())


def report(recorded: np.ndarray, stored: dict[str, list]) -> dict:
    runs = np.array([stored[s] for s in sorted(stored, key=int)])  # [R, N, 3]
    labels, translation_m, rotation_deg = runs[..., 0] > 0.5, runs[..., 1], runs[..., 2]
    held = labels.sum(axis=0)
    R = len(runs)
    ideal = _majority_correct(labels, recorded)
    beta = served_beta()
    correct = (beta > 0.5) == (recorded > 0.5)
    settled = (held == 0) | (held == R)
    flipped = ~settled
    # how the failing replays of unsettled trials fail: a drop, or a near miss of a threshold
    fails = ~labels & flipped[None]
    drop = fails & (translation_m > 2 * TRANSLATION_LIMIT_M)
    near = fails & ~drop & (translation_m < 1.5 * TRANSLATION_LIMIT_M) & (
        rotation_deg < 1.5 * ROTATION_LIMIT_DEG)
    n = len(recorded)
    return {
        "trials": n, "replays_per_trial": R,
        "p_histogram": {f"{k}/{R}": int(np.sum(held == k)) for k in range(R + 1)},
        "settled_fraction": float(settled.mean()),
        "agreement_with_recorded": float(np.mean(labels == (recorded > 0.5)[None])),
        "ideal_3mm_accuracy": float(ideal.mean()),
        "served_accuracy": float(correct.mean()),
        "served_errors_on_settled_points": float(np.sum(~correct & settled) / n),
        "served_errors_on_unsettled_points": float(np.sum(~correct & flipped) / n),
        "settled_trials_recorded_against_replays": int(np.sum(
            settled & ((held == R) != (recorded > 0.5)))),
        "served_accuracy_on_settled": float(correct[settled].mean()),
        "served_accuracy_on_unsettled": float(correct[flipped].mean()) if flipped.any()
        else None,
        "unsettled_failing_replays": int(fails.sum()),
        "of_which_drops_over_10cm": int(drop.sum()),
        "of_which_near_misses_under_1.5x_limits": int(near.sum()),
        "unsettled_failing_replays_over_rotation_only": int(np.sum(
            fails & (translation_m < TRANSLATION_LIMIT_M))),
        # per number of replays that hold: how the recorded label, the ideal and H fare
        "by_replays_held": {f"{k}/{R}": {
            "trials": int(np.sum(held == k)),
            "recorded_stable": float(np.mean(recorded[held == k] > 0.5)),
            "ideal_3mm_accuracy": float(np.mean(ideal[held == k])),
            "served_accuracy": float(np.mean(correct[held == k])),
            "served_mean_beta": float(np.mean(beta[held == k])),
        } for k in range(R + 1) if np.any(held == k)},
        "ideal_3mm_accuracy_on_settled": float(ideal[settled].mean()),
        "ideal_3mm_accuracy_on_unsettled": float(ideal[flipped].mean()) if flipped.any()
        else None,
        # the ideal from the first r replays: a lower estimate that rises with r
        "ideal_3mm_accuracy_by_replays": {str(r): _majority_accuracy(labels[:r], recorded)
                                          for r in range(2, R + 1, 2)},
        "served_accuracy_by_threshold": {f"{t:.2f}": float(np.mean(
            (beta > t) == (recorded > 0.5))) for t in np.arange(0.30, 0.71, 0.05)},
    }


def main(report_only: bool) -> None:
    records = [r for r in load_records(ROOT) if r["hand"] == HAND]
    groups = [[records[i] for i in idx] for idx in record_groups(records).values()]
    recorded = np.array([r["label"] for g in groups for r in g], np.float64)
    stored = json.loads(OUT.read_text())["replays"] if OUT.exists() else {}
    if not report_only:
        replay(groups, stored)
    result = report(recorded, stored)
    print(json.dumps(result, indent=2))
    payload = json.loads(OUT.read_text())
    payload["report"] = result
    OUT.write_text(json.dumps(payload) + "\n")


if __name__ == "__main__":
    main("--report" in sys.argv[1:])
