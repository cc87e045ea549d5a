"""Training and evaluation of the decision model from trial records.

The HOI of each trial is recomputed from its record: the object mesh from its spec at the
recorded pose (ground truth is fine here: this is training/evaluation data), sampled into a
surface cloud, against the hand at the recorded grasp. Training follows the paper: BCE, Adam
(lr 1e-4, weight decay 0.05), cosine schedule, Gaussian noise 5 mm on coordinates and 0.02 on
normals.
"""

from __future__ import annotations

import json
import sys
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from services.scorer.hoi import extract_hoi
from services.scorer.model import DecisionModel

OBJECT_SAMPLES = 2048


@dataclass
class HoiDataset:
    features: np.ndarray  # float32 [N, M, 12]
    mask: np.ndarray  # bool [N, M]
    labels: np.ndarray  # float32 [N]
    hands: np.ndarray  # str [N]

    def subset(self, keep: np.ndarray) -> HoiDataset:
        return HoiDataset(self.features[keep], self.mask[keep], self.labels[keep],
                          self.hands[keep])

    def __len__(self) -> int:
        return len(self.labels)


def load_records(root: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for path in sorted(root.glob("*/shard_*.jsonl"))
            for line in path.read_text().splitlines() if line.strip()]


def build_dataset(records: list[dict[str, Any]]) -> HoiDataset:
    from adavlg.codecs import quat_xyzw_to_matrix
    from services.hands.registry import load_hand
    from sim_harness.objects import ObjectSpec, build_asset
    from sim_harness.splits import procedural_split, random_urdf_split

    groups: dict[tuple, list[int]] = defaultdict(list)
    for i, r in enumerate(records):
        key = (r["hand"], r["object_kind"], r["object_seed"], tuple(r["object_position_m"]),
               tuple(r["object_orientation_xyzw"]))
        groups[key].append(i)
    feats, masks = [], []
    order: list[int] = []
    for (hand_name, kind, seed, pos, quat), idx in groups.items():
        split = (random_urdf_split(seed) if kind == "random_urdf" else procedural_split(seed))
        mesh = build_asset(ObjectSpec(kind, seed, split)).mesh()
        T = np.eye(4)
        T[:3, :3] = quat_xyzw_to_matrix(np.array(quat))
        T[:3, 3] = pos
        mesh = mesh.copy().apply_transform(T)
        pts, faces = mesh.sample(OBJECT_SAMPLES, return_index=True, seed=0)
        hand = load_hand(hand_name)
        hoi = extract_hoi(hand, np.array([records[i]["T_world_base"] for i in idx]),
                          np.array([records[i]["q_full"] for i in idx]), np.asarray(pts),
                          np.asarray(mesh.face_normals[faces]))
        feats.append(hoi.features)
        masks.append(hoi.mask)
        order.extend(idx)
    recs = [records[i] for i in order]
    return HoiDataset(np.concatenate(feats), np.concatenate(masks),
                      np.array([r["label"] for r in recs], np.float32),
                      np.array([r["hand"] for r in recs]))


def save_dataset(ds: HoiDataset, path: Path) -> None:
    np.savez_compressed(path, features=ds.features, mask=ds.mask, labels=ds.labels,
                        hands=ds.hands)


def load_dataset(path: Path) -> HoiDataset:
    with np.load(path, allow_pickle=False) as z:
        return HoiDataset(z["features"], z["mask"], z["labels"], z["hands"])


def augment(features: torch.Tensor, mask: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
    noise = torch.zeros_like(features)
    noise[..., 0:3] = torch.randn(features[..., 0:3].shape, generator=gen) * 0.005
    noise[..., 6:9] = torch.randn(features[..., 6:9].shape, generator=gen) * 0.005
    noise[..., 3:6] = torch.randn(features[..., 3:6].shape, generator=gen) * 0.02
    noise[..., 9:12] = torch.randn(features[..., 9:12].shape, generator=gen) * 0.02
    return (features + noise) * mask[..., None]


def train_model(ds: HoiDataset, epochs: int = 40, batch: int = 128, lr: float = 1e-3,
                weight_decay: float = 0.05, seed: int = 0) -> DecisionModel:
    torch.manual_seed(seed)
    gen = torch.Generator().manual_seed(seed)
    model = DecisionModel()
    opt = torch.optim.AdamW(model.parameters(), lr=lr, weight_decay=weight_decay)
    steps = epochs * max(1, -(-len(ds) // batch))
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=steps)
    X = torch.from_numpy(ds.features)
    Mk = torch.from_numpy(ds.mask)
    Y = torch.from_numpy(ds.labels)
    pos_weight = ((1 - Y.mean()) / Y.mean().clamp(min=1e-6)).detach()  # class balance
    t0 = time.monotonic()
    for epoch in range(epochs):
        perm = torch.randperm(len(ds), generator=gen)
        total = 0.0
        model.train()
        for s in range(0, len(ds), batch):
            b = perm[s:s + batch]
            logits = model(augment(X[b], Mk[b], gen), Mk[b])
            loss = F.binary_cross_entropy_with_logits(logits, Y[b], pos_weight=pos_weight)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            total += float(loss.detach()) * len(b)
        print(f"\r  epoch {epoch + 1}/{epochs}  loss {total / len(ds):.4f}  "
              f"{time.monotonic() - t0:5.0f} s", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    model.eval()
    return model


@torch.no_grad()
def predict(model: DecisionModel, features: np.ndarray, mask: np.ndarray,
            batch: int = 512) -> np.ndarray:
    out = []
    for s in range(0, len(features), batch):
        logits = model(torch.from_numpy(features[s:s + batch]),
                       torch.from_numpy(mask[s:s + batch]))
        out.append(torch.sigmoid(logits).numpy())
    return np.concatenate(out) if out else np.zeros(0, np.float32)


def roc_auc(scores: np.ndarray, labels: np.ndarray) -> float:
    pos, neg = scores[labels > 0.5], scores[labels <= 0.5]
    if len(pos) == 0 or len(neg) == 0:
        return float("nan")
    ranks = np.concatenate([pos, neg]).argsort().argsort().astype(np.float64)
    return float((ranks[:len(pos)].sum() - len(pos) * (len(pos) - 1) / 2) / (len(pos) * len(neg)))


def evaluate(beta: np.ndarray, ds: HoiDataset) -> dict[str, dict[str, float]]:
    rows = {}
    for h in sorted(set(ds.hands.tolist())):
        sel = ds.hands == h
        rows[h] = {"trials": int(sel.sum()),
                   "accuracy": float(np.mean((beta[sel] > 0.5) == (ds.labels[sel] > 0.5))),
                   "auc": roc_auc(beta[sel], ds.labels[sel]),
                   "positive_rate": float(ds.labels[sel].mean())}
    return rows


def force_closure_score(ds: HoiDataset) -> np.ndarray:
    """Analytic baseline: Nguyen's two-contact antipodal test on the extracted contacts.

    For every pair of contacts (c_i, c_j) with inward normals -n_i, -n_j, the pair closes at
    friction mu iff both normals lie within atan(mu) of the line c_i -> c_j; the score is the
    cosine of the smaller of the two angles of the best pair (1 = perfectly antipodal).
    """
    p = ds.features[..., 0:3]
    n = ds.features[..., 3:6]
    d = p[:, None, :, :] - p[:, :, None, :]  # c_j - c_i, [N, M, M, 3]
    d /= np.linalg.norm(d, axis=-1, keepdims=True) + 1e-9
    cos_i = np.einsum("nimk,nik->nim", d, -n)  # inward normal at i along i -> j
    cos_j = np.einsum("nimk,nmk->nim", -d, -n)  # inward normal at j along j -> i
    both = np.minimum(cos_i, cos_j)
    valid = ds.mask[:, :, None] & ds.mask[:, None, :]
    both = np.where(valid, both, -1.0)
    return both.reshape(len(ds), -1).max(axis=1).clip(-1, 1)
