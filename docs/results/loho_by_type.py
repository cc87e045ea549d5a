"""Where the leave-one-hand-out models err, by grasp type and contact count (validation only;
docs/results/loho_by_type.md). Run from the repository root:
``python docs/results/loho_by_type.py [hand ...]`` (default allegro dh3)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import services.scorer.train as train_lib
from services.scorer.model import load_model


def plain_loho(hand: str) -> Path:
    """The 12-channel leave-one-hand-out model of ``hand`` trained on F's data: the served
    suite's, or its copy in suite_F_plain where a closing-channel model replaced it."""
    kept = Path(f"data/scorer/models/experiments/corrected_labels/suite_F_plain/loho_{hand}.pt")
    return kept if kept.is_file() else Path(f"data/scorer/models/loho_{hand}.pt")


def rows_types(root: Path) -> tuple[train_lib.HoiDataset, np.ndarray]:
    """A split's cached HOI dataset and each row's grasp type."""
    ds = train_lib.cached_dataset(root)
    records = train_lib.load_records(root)
    # the dataset's row order: record groups in order (train_lib.build_dataset)
    records = [records[i] for idx in train_lib.record_groups(records).values() for i in idx]
    return ds, np.array([r["grasp_type"] for r in records])


def main(hands: list[str]) -> None:
    ds, types_all = rows_types(Path("data/scorer/v2/validation"))
    for hand in hands:
        model = load_model(plain_loho(hand))
        sel = np.flatnonzero(ds.hands == hand)
        beta = train_lib.predict(model, ds.features[sel], ds.mask[sel], ds.up_grasp[sel],
                                 ds.object_grasp[sel], ds.counts[sel])
        label, types = ds.labels[sel] > 0.5, types_all[sel]
        right = (beta > 0.5) == label
        print(f"\n{hand} left out: {len(sel)} validation trials, accuracy {right.mean():.1%}, "
              f"positive rate {label.mean():.1%}, predicted positive {(beta > 0.5).mean():.1%}")
        print("| grasp type | trials | positive | predicted positive | accuracy | ROC-AUC |")
        print("|---|---|---|---|---|---|")
        for t in sorted(set(types.tolist())):
            k = types == t
            auc = train_lib.roc_auc(beta[k], label[k].astype(float))
            print(f"| {t} | {k.sum()} | {label[k].mean():.0%} | {(beta[k] > 0.5).mean():.0%} | "
                  f"{right[k].mean():.0%} | {auc:.2f} |")


if __name__ == "__main__":
    main(sys.argv[1:] or ["allegro", "dh3"])
