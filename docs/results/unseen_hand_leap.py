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


def main() -> None:
    model = load_model(Path(SERVED_WEIGHTS))
    rows, thresholds = [], {}
    for split in ("validation", "heldout"):
        ds = build_dataset(load_records(ROOT / split))
        beta = predict(model, ds.features, ds.mask, ds.up_grasp, ds.object_grasp, ds.counts)
        rows.append(_row("leap", split, "joint (served, never saw leap)", beta, ds.labels, 0.5))
        for name, score in (("cgr_probability", ds.cgr_probability),
                            ("force_closure", force_closure_score(ds))):
            ok = np.isfinite(score)
            thresholds.setdefault(name, best_threshold(score[ok], ds.labels[ok]))
            rows.append(_row("leap", split, name, score[ok], ds.labels[ok], thresholds[name]))
    (HERE / "unseen_hand_leap.json").write_text(json.dumps(
        {"weights": str(SERVED_WEIGHTS), "data": str(ROOT), "rows": rows}, indent=2) + "\n")
    print("| split | model | trials | positive rate | accuracy | balanced accuracy | ROC-AUC |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['split']} | {r['model']} | {r['trials']} | {r['positive_rate']:.1%} | "
              f"{r['accuracy']:.1%} | {r['balanced_accuracy']:.1%} | {r['auc']:.3f} |")


if __name__ == "__main__":
    main()
