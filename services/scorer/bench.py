"""`adavlg bench scorer`: accuracy and ROC-AUC of beta against fresh simulated outcomes, per
hand and split, for the learned model and the analytic force-closure baseline."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from services.scorer.model import DecisionModel
from services.scorer.train import (
    build_dataset,
    evaluate,
    force_closure_score,
    load_records,
    predict,
    roc_auc,
)


def run_scorer_bench(weights: Path, data_root: Path, splits: tuple[str, ...] = (
        "validation", "heldout")) -> dict[str, Any]:
    model = DecisionModel()
    model.load_state_dict(torch.load(weights, weights_only=True))
    model.eval()
    rows: list[dict[str, Any]] = []
    speed = None
    for split in splits:
        root = data_root / split
        if not root.is_dir():
            continue
        ds = build_dataset(load_records(root))
        t0 = time.perf_counter()
        beta = predict(model, ds.features, ds.mask)
        speed = len(ds) / max(time.perf_counter() - t0, 1e-9)
        for hand, r in evaluate(beta, ds).items():
            rows.append({"hand": hand, "split": split, "model": "joint", **r})
        fc = force_closure_score(ds)
        for hand in sorted(set(ds.hands.tolist())):
            sel = ds.hands == hand
            # The baseline's threshold is its best on the same data: generous to it.
            thr = np.quantile(fc[sel], 1 - ds.labels[sel].mean())
            rows.append({"hand": hand, "split": split, "model": "force_closure",
                         "trials": int(sel.sum()),
                         "accuracy": float(np.mean((fc[sel] >= thr) == (ds.labels[sel] > 0.5))),
                         "auc": roc_auc(fc[sel], ds.labels[sel]),
                         "positive_rate": float(ds.labels[sel].mean())})
    return {"rows": rows, "model_candidates_per_s": speed}


def markdown(result: dict[str, Any]) -> str:
    lines = [f"Weights `{result.get('weights', '')}`; `{result.get('command', '')}`. The "
             "force-closure threshold is chosen on the evaluated data itself (generous to it).",
             "", "| hand | split | model | trials | positive | accuracy | ROC-AUC |",
             "|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        lines.append(f"| {r['hand']} | {r['split']} | {r['model']} | {r['trials']} | "
                     f"{r['positive_rate']:.0%} | {r['accuracy']:.1%} | {r['auc']:.3f} |")
    return "\n".join(lines) + "\n"


def write(result: dict[str, Any], out: Path) -> None:
    out.write_text(json.dumps(result, indent=2) + "\n")
    out.with_suffix(".md").write_text(markdown(result))
