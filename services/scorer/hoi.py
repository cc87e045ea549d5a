"""Hand-object interaction (HOI) representation (paper eqs. base_hand_object_distance to
base_hoi_representation_definition), vectorised over candidates.

For each candidate (T_world_base, q_full): hand surface points and normals by batched FK; the
object points within delta_d of the hand are the contacts X, each paired with its nearest hand
point. The object-centric feature cloud per candidate is ``[p_o | n_o, p_h, n_h]``
(|X| x (3 + 9)), expressed in the candidate's hand base frame so the model sees the grasp, not
where it stands in the world.

One KD-tree over the object answers every hand point of every candidate at once (bounded by
delta_d), so the cost grows with contacts, not with hand x object point pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from services.hands.model import HandModel

DELTA_D_M = 0.01


@dataclass
class HoiBatch:
    """Contacts of K candidates, padded to ``max_contacts``."""

    features: np.ndarray  # float32 [K, M, 12]: p_o, n_o, p_h, n_h in the hand base frame
    mask: np.ndarray  # bool [K, M], True = a real contact pair
    counts: np.ndarray  # int32 [K], |X| per candidate (before truncation to M)

    def __len__(self) -> int:
        return len(self.counts)


def extract_hoi(hand: HandModel, T_world_base: np.ndarray, q_full: np.ndarray,
                object_points_m: np.ndarray, object_normals: np.ndarray,
                delta_d_m: float = DELTA_D_M, max_contacts: int = 64,
                tree: cKDTree | None = None) -> HoiBatch:
    """HOI of K candidates against one object cloud (world frame)."""
    T = np.asarray(T_world_base, np.float64)
    K = len(T)
    pts_b, nrm_b, _ = hand.surface_points_at(np.asarray(q_full))  # [K, P, 3] base frame
    P = pts_b.shape[1]
    pts_w = np.einsum("kij,kpj->kpi", T[:, :3, :3], pts_b) + T[:, None, :3, 3]
    obj_p = np.asarray(object_points_m, np.float64)
    obj_n = np.asarray(object_normals, np.float64)
    tree = tree or cKDTree(obj_p)
    dist, o_idx = tree.query(pts_w.reshape(-1, 3), k=1, distance_upper_bound=delta_d_m)
    hit = np.flatnonzero(np.isfinite(dist))
    k_idx, p_idx = np.divmod(hit, P)
    o_hit, d_hit = o_idx[hit], dist[hit]
    # One pair per (candidate, object point): the nearest hand point that reached it.
    order = np.lexsort((d_hit, o_hit, k_idx))
    k_s, o_s, p_s = k_idx[order], o_hit[order], p_idx[order]
    first = np.ones(len(k_s), bool)
    first[1:] = (k_s[1:] != k_s[:-1]) | (o_s[1:] != o_s[:-1])
    k_s, o_s, p_s = k_s[first], o_s[first], p_s[first]
    counts = np.bincount(k_s, minlength=K).astype(np.int32)
    # Slot of each pair within its candidate; pairs beyond max_contacts are dropped.
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    slot = np.arange(len(k_s)) - starts[k_s]
    keep = slot < max_contacts
    k_s, o_s, p_s, slot = k_s[keep], o_s[keep], p_s[keep], slot[keep]
    R_bw = np.swapaxes(T[:, :3, :3], 1, 2)  # world -> base rotation per candidate
    po = np.einsum("nij,nj->ni", R_bw[k_s], obj_p[o_s] - T[k_s, :3, 3])
    no = np.einsum("nij,nj->ni", R_bw[k_s], obj_n[o_s])
    feats = np.zeros((K, max_contacts, 12), np.float32)
    mask = np.zeros((K, max_contacts), bool)
    feats[k_s, slot] = np.concatenate([po, no, pts_b[k_s, p_s], nrm_b[k_s, p_s]], axis=1)
    mask[k_s, slot] = True
    return HoiBatch(feats, mask, counts)
