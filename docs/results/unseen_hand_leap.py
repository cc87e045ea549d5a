"""The served scorer on a hand it never saw: LEAP (`services/hands/examples/leap`, added as
data with `adavlg hands add`), on fresh trials of validation and held-out objects, against the
two analytic baselines with `bench scorer`'s protocol (baseline thresholds chosen on
validation). Reporting only: nothing is trained or chosen on these trials.

    export ADAVLG_HANDS_DIR=$PWD/logs/hands_leap
    adavlg hands add services/hands/examples/leap/hand.urdf services/hands/examples/leap/spec.yaml
    adavlg scorer gen-data --split validation --hands leap --trials 380 --per-shard 10 --seed 1 \\
        --candidates-from mesh --out data/scorer/unseen/validation
    adavlg scorer gen-data --split heldout --hands leap --trials 250 --per-shard 10 --seed 2 \\
        --candidates-from mesh --out data/scorer/unseen/heldout
    python docs/results/unseen_hand_leap.py      # unseen_hand_leap.json, table on stdout
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from services.scorer.bench import _row, best_threshold
from services.scorer.model import SERVED_WEIGHTS, load_model
from services.scorer.train import build_dataset, force_closure_score, load_records, predict

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1] / "data" / "scorer" / "unseen"


def platt(beta: np.ndarray, labels: np.ndarray) -> tuple[float, float]:
    """(a, b) of sigmoid(a logit(beta) + b) fitted to ``labels`` by maximum likelihood."""
    from scipy.optimize import minimize

    z = _logit(beta)

    def nll(p: np.ndarray) -> float:
        q = 1 / (1 + np.exp(-(p[0] * z + p[1])))
        return -float(np.mean(labels * np.log(q + 1e-9) + (1 - labels) * np.log(1 - q + 1e-9)))

    a, b = minimize(nll, np.array([1.0, 0.0])).x
    return float(a), float(b)


def _logit(beta: np.ndarray) -> np.ndarray:
    p = np.clip(beta.astype(np.float64), 1e-6, 1 - 1e-6)
    return np.log(p / (1 - p))


def main() -> None:
    model = load_model(Path(SERVED_WEIGHTS))
    rows, thresholds, betas = [], {}, {}
    for split in ("validation", "heldout"):
        ds = build_dataset(load_records(ROOT / split))
        beta = predict(model, ds.features, ds.mask, ds.up_grasp, ds.object_grasp, ds.counts)
        betas[split] = (beta, ds.labels)
        rows.append(_row("leap", split, "joint (served, never saw leap)", beta, ds.labels, 0.5))
        for name, score in (("cgr_probability", ds.cgr_probability),
                            ("force_closure", force_closure_score(ds))):
            ok = np.isfinite(score)
            thresholds.setdefault(name, best_threshold(score[ok], ds.labels[ok]))
            rows.append(_row("leap", split, name, score[ok], ds.labels[ok], thresholds[name]))
    # Would calibrating beta on the new hand's validation trials fix its threshold?
    (bv, yv), (bh, yh) = betas["validation"], betas["heldout"]
    thr = best_threshold(bv, yv)
    a, b = platt(bv, yv)
    calibration = {
        "heldout_accuracy_at_0.5": float(np.mean((bh > 0.5) == (yh > 0.5))),
        "validation_best_threshold": thr,
        "heldout_accuracy_at_that_threshold": float(np.mean((bh > thr) == (yh > 0.5))),
        "platt_a_b": [a, b],
        "heldout_accuracy_platt": float(np.mean((a * _logit(bh) + b > 0) == (yh > 0.5)))}
    (HERE / "unseen_hand_leap.json").write_text(json.dumps(
        {"weights": str(SERVED_WEIGHTS), "data": str(ROOT), "rows": rows,
         "calibration_on_validation": calibration}, indent=2) + "\n")
    print("| split | model | trials | positive rate | accuracy | balanced accuracy | ROC-AUC |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['split']} | {r['model']} | {r['trials']} | {r['positive_rate']:.1%} | "
              f"{r['accuracy']:.1%} | {r['balanced_accuracy']:.1%} | {r['auc']:.3f} |")
    print(json.dumps(calibration, indent=2))


if __name__ == "__main__":
    main()
