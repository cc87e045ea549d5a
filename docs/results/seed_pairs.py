"""Paired comparison of decision models on the same validation trials (contacts_32.md,
"Paired comparison"): per hand, the trials only one of two models gets right, and the exact
two-sided McNemar p-value on them. Then the same for the validation clutter runs, which share
their scenes and seeds trial by trial. Validation only.

    python docs/results/seed_pairs.py
"""

from __future__ import annotations

import json
from math import comb
from pathlib import Path

import numpy as np
import torch

from services.scorer.model import load_model
from services.scorer.train import cached_dataset, predict

MODELS = Path("data/scorer/models")
RESULTS = Path(__file__).parent
REFERENCE = MODELS / "experiments/crease/H.pt"  # H, seed 0 (served until a rule replaces it)
OTHERS = {"H-seed1": MODELS / "experiments/contacts/H_seed1.pt",
          "K32": MODELS / "experiments/contacts/K32.pt",
          "K32-seed1": MODELS / "experiments/contacts/K32_seed1.pt",
          "H40": MODELS / "experiments/contacts/H40.pt",
          "H36": MODELS / "experiments/contacts/H36.pt",
          "H32": MODELS / "experiments/contacts/H32.pt"}
# validation clutter runs (seed 20000, 20 scenes, scorer_type_prior), compared in pairs
CLUTTER_RUNS = {"H": "clutter_validation_crease_H", "H-seed1": "clutter_validation_H_seed1",
                "H@48": "clutter_validation_H_at_48", "K32": "clutter_validation_K32",
                "K32-seed1": "clutter_validation_K32_seed1"}
CLUTTER_PAIRS = (("H", "H-seed1"), ("H", "H@48"), ("H", "K32"), ("H-seed1", "K32"),
                 ("H", "K32-seed1"), ("H-seed1", "K32-seed1"), ("K32", "K32-seed1"))
HANDS = ("allegro", "dh3", "inspire", "parallel")


def mcnemar_p(only_a: int, only_b: int) -> float:
    """Exact two-sided McNemar test: P(a split at least this uneven | each discordant trial
    a fair coin)."""
    n, k = only_a + only_b, min(only_a, only_b)
    if n == 0:
        return 1.0
    return min(1.0, 2 * sum(comb(n, i) for i in range(k + 1)) / 2 ** n)


def discordance(a_ok: np.ndarray, b_ok: np.ndarray) -> tuple[int, int, int, int, float]:
    """Two models' outcomes on the same trials: each one's successes, the trials only a and
    only b gets right, and the McNemar p-value on those."""
    only_a, only_b = int(np.sum(a_ok & ~b_ok)), int(np.sum(b_ok & ~a_ok))
    return int(a_ok.sum()), int(b_ok.sum()), only_a, only_b, mcnemar_p(only_a, only_b)


def correct(path: Path, ds) -> np.ndarray:
    model = load_model(path)
    beta = predict(model, ds.features, ds.mask, ds.up_grasp, ds.object_grasp, ds.counts)
    return (beta > 0.5) == (ds.labels > 0.5)


def clutter_success(name: str) -> dict[tuple[str, str, int], bool]:
    """(hand, level, scene seed) -> top-1 success, from a clutter run's trial records."""
    rows = map(json.loads, (RESULTS / f"{name}.trials.jsonl").read_text().splitlines())
    return {(r["hand"], r["level"], r["scene_seed"]): r["outcome"] == "success" for r in rows}


def clutter_pairs() -> list[dict]:
    runs = {name: clutter_success(run) for name, run in CLUTTER_RUNS.items()}
    rows = []
    for a, b in CLUTTER_PAIRS:
        if runs[a].keys() != runs[b].keys():
            raise SystemExit(f"{CLUTTER_RUNS[b]}: not the scenes of {CLUTTER_RUNS[a]}")
        keys = list(runs[a])
        a_ok, b_ok = (np.array([runs[m][k] for k in keys]) for m in (a, b))
        hands = np.array([k[0] for k in keys])
        for hand in (*HANDS, "all"):
            sel = np.ones(len(keys), bool) if hand == "all" else hands == hand
            n_a, n_b, only_a, only_b, pval = discordance(a_ok[sel], b_ok[sel])
            rows.append({"a": a, "b": b, "hand": hand, "trials": int(sel.sum()),
                         "a_successes": n_a, "b_successes": n_b,
                         "only_a_succeeds": only_a, "only_b_succeeds": only_b,
                         "mcnemar_p": pval})
            print(f"clutter {a:8s} vs {b:8s} {hand:9s} {n_a} vs {n_b} of {int(sel.sum())}  "
                  f"only {a} {only_a}  only {b} {only_b}  p {pval:.2f}")
    return rows


def main() -> None:
    torch.set_num_threads(1)
    ds = cached_dataset(Path("data/scorer/v2/validation"), False, "perceived_crease")
    ref = correct(REFERENCE, ds)
    rows = []
    for name, path in OTHERS.items():
        other = correct(path, ds)
        for hand in sorted(set(ds.hands.tolist())):
            sel = ds.hands == hand
            n_h, n_o, only_h, only_o, pval = discordance(ref[sel], other[sel])
            rows.append({"model": name, "hand": hand, "trials": int(sel.sum()),
                         "H_correct": n_h, "model_correct": n_o,
                         "only_H_correct": only_h, "only_model_correct": only_o,
                         "mcnemar_p": pval})
            print(f"{name:8s} {hand:9s} H {n_h}/{int(sel.sum())}  {name} {n_o}  "
                  f"only H {only_h}  only {name} {only_o}  p {pval:.2f}")
    out = {"trials": rows, "clutter": clutter_pairs()}
    Path(__file__).with_suffix(".json").write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
