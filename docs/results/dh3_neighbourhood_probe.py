"""Are dh3's uncertain grasps coin tosses, or spread out? (dh3_ceiling.md, sections 8-9.)

Every dh3 validation trial replayed ``REPLAYS`` times at the protocol's settings, each replay
in its own random direction (`replay_outcomes` seeds 1..REPLAYS), the hand base moved d mm and
turned d degrees (3 by default). Per trial: the chance p that the grasp holds within that
neighbourhood, the majority of the replays as an ideal scorer at that resolution, and the
served model's errors split by whether the neighbourhood is settled (p = 0 or 1). Resumable:
each finished seed is kept in the JSON (``dh3_neighbourhood_probe.json`` at 3 mm,
``dh3_neighbourhood_probe_<d>mm.json`` otherwise); the report goes in it and, as a picture,
in the PNG beside it. Validation only. From the repository root:

    python docs/results/dh3_neighbourhood_probe.py [--jitter-mm D]            # replay, report
    python docs/results/dh3_neighbourhood_probe.py [--jitter-mm D] --report   # what is stored
"""

from __future__ import annotations

import argparse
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
HAND = "dh3"
REPLAYS = 8
TRANSLATION_LIMIT_M, ROTATION_LIMIT_DEG = 0.05, 30.0  # the protocol's success thresholds


def out_path(jitter_mm: float) -> Path:
    base = Path(__file__).with_suffix("")
    return Path(f"{base}.json" if jitter_mm == 3 else f"{base}_{jitter_mm:g}mm.json")


def _outcomes(job: tuple[list[dict], int, float]) -> list[list[float]]:
    records, seed, jitter_mm = job
    return [[o.label, o.translation_m, o.rotation_deg]
            for o in replay_outcomes(records, jitter_mm / 1000, jitter_mm, seed=seed)]


def replay(groups: list[list[dict]], stored: dict[str, list], jitter_mm: float) -> None:
    """Runs the seeds not yet in ``stored`` ({seed: [trial][label, translation_m,
    rotation_deg]}), saving after each."""
    path = out_path(jitter_mm)
    with ProcessPoolExecutor(2) as pool:
        for seed in range(1, REPLAYS + 1):
            if str(seed) in stored:
                continue
            t0, rows = time.monotonic(), []
            for n, out in enumerate(pool.map(_outcomes, [(g, seed, jitter_mm) for g in groups])):
                rows += out
                print(f"\r  seed {seed}/{REPLAYS}: objects {n + 1}/{len(groups)} "
                      f"{time.monotonic() - t0:5.0f} s", end="", file=sys.stderr, flush=True)
            print(file=sys.stderr)
            stored[str(seed)] = rows
            path.write_text(json.dumps({"hand": HAND, "split": ROOT.name,
                                        "jitter_m": jitter_mm / 1000, "jitter_deg": jitter_mm,
                                        "replays": stored}) + "\n")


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
        "ideal_accuracy": float(ideal.mean()),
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
            "ideal_accuracy": float(np.mean(ideal[held == k])),
            "served_accuracy": float(np.mean(correct[held == k])),
            "served_mean_beta": float(np.mean(beta[held == k])),
        } for k in range(R + 1) if np.any(held == k)},
        "ideal_accuracy_on_settled": float(ideal[settled].mean()),
        "ideal_accuracy_on_unsettled": float(ideal[flipped].mean()) if flipped.any()
        else None,
        # the ideal from the first r replays: a lower estimate that rises with r
        "ideal_accuracy_by_replays": {
            str(r): float(_majority_correct(labels[:r], recorded).mean())
            for r in range(2, R + 1, 2)},
        "served_accuracy_by_threshold": {f"{t:.2f}": float(np.mean(
            (beta > t) == (recorded > 0.5))) for t in np.arange(0.30, 0.71, 0.05)},
    }


def plot(result: dict, jitter_mm: float, path: Path) -> None:
    """Per number of replays that hold: how many trials, and the ideal's and H's accuracy."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bins = result["by_replays_held"]
    x = np.arange(len(bins))
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    top.bar(x, [b["trials"] for b in bins.values()], color="0.6")
    top.set(ylabel="dh3 validation trials",
            title=f"dh3, {jitter_mm:g} mm / {jitter_mm:g}° replays: ideal "
                  f"{result['ideal_accuracy']:.1%}, served H {result['served_accuracy']:.1%}")
    bottom.plot(x, [b["ideal_accuracy"] for b in bins.values()], "o-",
                label="ideal (majority of the replays)")
    bottom.plot(x, [b["served_accuracy"] for b in bins.values()], "s-",
                label="served H, beta > 0.5")
    bottom.plot(x, [b["served_mean_beta"] for b in bins.values()], "^--", color="0.4",
                label="H's mean beta")
    bottom.set(xticks=x, xticklabels=list(bins), ylim=(0, 1.02),
               xlabel=f"replays that hold, of {result['replays_per_trial']}",
               ylabel="accuracy / beta")
    bottom.legend(fontsize=8, loc="lower center")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(report_only: bool, jitter_mm: float) -> None:
    out = out_path(jitter_mm)
    records = [r for r in load_records(ROOT) if r["hand"] == HAND]
    groups = [[records[i] for i in idx] for idx in record_groups(records).values()]
    recorded = np.array([r["label"] for g in groups for r in g], np.float64)
    stored = json.loads(out.read_text())["replays"] if out.exists() else {}
    if not report_only:
        replay(groups, stored, jitter_mm)
    result = report(recorded, stored)
    print(json.dumps(result, indent=2))
    payload = json.loads(out.read_text())
    payload["report"] = result
    out.write_text(json.dumps(payload) + "\n")
    plot(result, jitter_mm, out.with_suffix(".png"))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jitter-mm", type=float, default=3.0,
                        help="hand base moved this many mm and turned as many degrees")
    parser.add_argument("--report", action="store_true", help="report what is stored")
    args = parser.parse_args()
    main(args.report, args.jitter_mm)
