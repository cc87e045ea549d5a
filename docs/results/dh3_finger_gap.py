"""dh3 diagnostic (docs/results/dh3_ceiling.md, section 12): how far is each dh3 finger from
the object cloud at the grasp joints, and do the served model's errors gather where a finger
lies beyond delta_d (1 cm), outside the HOI? Validation only. From the repository root:
``python docs/results/dh3_finger_gap.py`` (about 15 s; writes ``dh3_finger_gap.json``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from pykdtree.kdtree import KDTree

import services.scorer.train as train_lib
from services.hands.registry import load_hand
from services.scorer.hoi import DELTA_D_M, grasp_frames, squeeze_target
from services.scorer.model import load_model
from services.scorer.scoring import score_candidates

ROOT = Path("data/scorer/v2/validation")
WEIGHTS = Path("data/scorer/models/decision_model.pt")


def finger_gaps(hand, T_world_base: np.ndarray, q: np.ndarray, tree: KDTree,
                finger_of_point: np.ndarray) -> np.ndarray:
    """[K, 3]: each finger's closest surface point to the object cloud (m)."""
    p, _, _ = hand.surface_points_at(q)
    pw = np.einsum("kij,kpj->kpi", T_world_base[:, :3, :3], p) + T_world_base[:, None, :3, 3]
    d = tree.query(pw.reshape(-1, 3))[0].reshape(len(q), -1)
    return np.stack([d[:, finger_of_point == f].min(axis=1) for f in range(3)], axis=1)


def main() -> None:
    recs = [r for r in train_lib.load_records(ROOT) if r["hand"] == "dh3"]
    hand = load_hand("dh3")
    model = load_model(WEIGHTS)
    # dh3's links: base, then f<i>_knuckle / _prox / _tip for fingers 1-3
    finger_of_link = np.array([-1 if n == "base" else int(n[1]) - 1 for n in hand.geom_links])
    finger_of_point = finger_of_link[hand.surface_link_index]
    gap_full, gap_squeeze, beta, labels = [], [], [], []
    for key, idx in train_lib.record_groups(recs).items():
        pts, nrm = train_lib._group_cloud(key[1:])
        tree = KDTree(np.ascontiguousarray(pts, np.float64), leafsize=16)
        T = np.array([recs[i]["T_world_base"] for i in idx])
        q = np.array([recs[i]["q_full"] for i in idx])
        q_sq = squeeze_target(q, np.array([recs[i]["q_preshape"] for i in idx]))
        gap_full.append(finger_gaps(hand, T, q, tree, finger_of_point))
        gap_squeeze.append(finger_gaps(hand, T, q_sq, tree, finger_of_point))
        frames = grasp_frames(hand, [recs[i]["grasp_type"] for i in idx],
                              np.array([recs[i]["width_m"] for i in idx]))
        beta.append(score_candidates(model, hand, T, q, frames, pts, nrm)[0])
        labels.extend(recs[i]["label"] for i in idx)
    full, squeeze = np.concatenate(gap_full), np.concatenate(gap_squeeze)
    right = (np.concatenate(beta) > 0.5) == (np.array(labels) > 0.5)
    lab = np.array(labels, float)

    def row(sel: np.ndarray) -> dict:
        return {"trials": int(sel.sum()), "positive_rate": float(lab[sel].mean()),
                "accuracy": float(right[sel].mean())} if sel.any() else {"trials": 0}

    report = {"weights": str(WEIGHTS), "trials": len(lab), "accuracy": float(right.mean()),
              "fingers_within": {}, "fingers_reaching_only_at_squeeze": {}}
    for bound_m in (DELTA_D_M, 0.02, 0.03):
        n = (full <= bound_m).sum(axis=1)
        report["fingers_within"][f"{bound_m * 100:g} cm"] = {
            str(k): row(n == k) for k in range(4)}
    # beyond delta_d at the grasp joints (no contact in the HOI), within 3 mm at the squeeze
    hidden = ((full > DELTA_D_M) & (squeeze <= 0.003)).sum(axis=1)
    report["fingers_reaching_only_at_squeeze"] = {str(k): row(hidden == k) for k in range(4)}
    Path(__file__).with_suffix(".json").write_text(json.dumps(report, indent=1) + "\n")
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
