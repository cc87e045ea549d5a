"""Hand-object interaction (HOI) representation (paper eqs. base_hand_object_distance to
base_hoi_representation_definition), vectorised over candidates.

For each candidate (T_world_base, q_full): hand surface points and normals by batched FK; the
object points within delta_d of the hand are the contacts X, each paired with its nearest hand
point. The object-centric feature cloud per candidate is ``[p_o | n_o, p_h, n_h]``
(|X| x (3 + 9)), expressed in the candidate's grasp frame -- the palm contact frame (PCF) of
its grasp type at its width: x = closing direction, z = approach, origin between the contact
sides -- so the model sees the grasp, not where it stands in the world nor how a hand's URDF
happens to orient its base (approach +z on one hand, -x on another; a model cannot transfer
across hands in base-frame coordinates). The world frame adds one thing: which way gravity
pulls (``up_grasp``), since a grasp that holds an object from above can drop it from the side.

One KD-tree over the object answers every hand point of every candidate at once (bounded by
delta_d), so the cost grows with contacts, not with hand x object point pairs. The tree is
pykdtree's: the same exact nearest neighbours as scipy's cKDTree, its queries a third faster
here (they are most of the HOI's time).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np
from pykdtree.kdtree import KDTree
from threadpoolctl import ThreadpoolController

from services.hands.model import HandModel

DELTA_D_M = 0.01
# Contacts kept per candidate unless asked otherwise: the width of the training datasets,
# and the most a model may take (`ModelConfig.max_contacts`).
MAX_CONTACTS = 64


@dataclass
class HoiBatch:
    """Contacts of K candidates, padded to ``max_contacts``."""

    features: np.ndarray  # float32 [K, M, 12]: p_o (m), n_o, p_h (m), n_h in the grasp frame
    mask: np.ndarray  # bool [K, M], True = a real contact pair
    counts: np.ndarray  # int32 [K], |X| per candidate (before truncation to M)
    up_grasp: np.ndarray  # float32 [K, 3]: world +z (against gravity) in the grasp frame
    # float32 [K, 6]: the object cloud's centroid (m) and its RMS extent along each axis (m),
    # in the grasp frame -- where the object's weight acts relative to the contacts
    object_grasp: np.ndarray
    # float32 [K, M, 3] or None: each contact's hand point displacement (m, grasp frame) from
    # q_full to the closing target (`extract_hoi`'s ``q_closing``)
    closing: np.ndarray | None = None

    def channels(self) -> np.ndarray:
        """float32 [K, M, 12 or 15]: the decision model's per-contact input, the closing
        channels last when they were extracted."""
        if self.closing is None:
            return self.features
        return np.concatenate([self.features, self.closing], axis=2)

    def __len__(self) -> int:
        return len(self.counts)


def _expand(start: np.ndarray, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CSR expansion: for each i, every element of range(start[ids[i]], start[ids[i] + 1]);
    returns (i per element, element)."""
    sizes = start[ids + 1] - start[ids]
    owner = np.repeat(np.arange(len(ids)), sizes)
    return owner, np.arange(len(owner)) - np.repeat(np.cumsum(sizes) - sizes, sizes) + \
        start[ids][owner]


@cache
def _openmp() -> ThreadpoolController:
    """The OpenMP runtimes loaded so far -- pykdtree's among them (imported above)."""
    return ThreadpoolController().select(user_api="openmp")


def _query(tree: KDTree, points: np.ndarray, bound_m: float, workers: int,
           ) -> tuple[np.ndarray, np.ndarray]:
    """(distance, index) of each point's nearest tree point within ``bound_m`` (inf and
    len(tree) beyond it), on ``workers`` OpenMP threads."""
    with _openmp().limit(limits=workers):
        return tree.query(np.ascontiguousarray(points, np.float64), k=1,
                          distance_upper_bound=bound_m)


def _near(tree: KDTree, T_world_link: np.ndarray, k: np.ndarray, link: np.ndarray,
          centre_link: np.ndarray, reach_m: np.ndarray, ids: np.ndarray, workers: int = 1,
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (k, ids) rows whose sphere -- centre in frame ``link`` of candidate ``k``, radius
    ``reach_m`` -- holds an object point (all arguments aligned row by row), with the
    distance from each kept centre to its nearest object point."""
    Tw = T_world_link[k, link]
    c_w = np.einsum("nij,nj->ni", Tw[:, :3, :3], centre_link) + Tw[:, :3, 3]
    d, _ = _query(tree, c_w, float(reach_m.max(initial=0.0)), workers)
    keep = d <= reach_m
    return k[keep], ids[keep], d[keep]


def object_in_grasp(T_world_grasp: np.ndarray, object_points_m: np.ndarray) -> np.ndarray:
    """float32 [K, 6]: the cloud's centroid and RMS extent along each grasp-frame axis, from
    its mean and covariance (one pass over the cloud, whatever K)."""
    out = np.zeros((len(T_world_grasp), 6), np.float32)
    if len(object_points_m) == 0:
        return out
    centre_w = object_points_m.mean(axis=0)
    cov_w = np.cov(object_points_m.T, bias=True).reshape(3, 3)
    R_gw = np.swapaxes(T_world_grasp[:, :3, :3], 1, 2)
    out[:, :3] = np.einsum("kij,kj->ki", R_gw, centre_w - T_world_grasp[:, :3, 3])
    out[:, 3:] = np.sqrt(np.maximum(np.einsum("kij,jl,kil->ki", R_gw, cov_w, R_gw), 0.0))
    return out


def grasp_frames(hand: HandModel, grasp_types: Sequence[str], width_m: np.ndarray,
                 ) -> np.ndarray:
    """T_base_grasp [K, 4, 4]: the PCF of each candidate's grasp type at its width (clamped
    to the type's range) in the hand base frame. Raises KeyError naming an unknown type."""
    names = hand.grasp_type_names
    index = {n: i for i, n in enumerate(names)}
    unknown = [t for t in grasp_types if t not in index]
    if unknown:
        raise KeyError(unknown[0])
    types = np.array([index[t] for t in grasp_types], np.int64)
    if not len(types):
        return np.zeros((0, 4, 4))
    return hand.lookup(types, np.asarray(width_m, np.float64))[1]


SQUEEZE_FRACTION = 1.0  # the executor's squeeze (sim_harness ExecutionOptions.squeeze_fraction)


def squeeze_target(q_full: np.ndarray, q_preshape: np.ndarray,
                   fraction: float = SQUEEZE_FRACTION) -> np.ndarray:
    """[K, n] the joints a grasp closes toward after reaching q_full: as far again past it as
    it came from the preshape (the harness's squeeze; a real hand's force-limited close)."""
    q = np.asarray(q_full, np.float64)
    return q + fraction * (q - np.asarray(q_preshape, np.float64))


def extract_hoi(hand: HandModel, T_world_base: np.ndarray, q_full: np.ndarray,
                T_base_grasp: np.ndarray, object_points_m: np.ndarray,
                object_normals: np.ndarray, delta_d_m: float = DELTA_D_M,
                max_contacts: int = MAX_CONTACTS, workers: int = 1,
                q_closing: np.ndarray | None = None) -> HoiBatch:
    """HOI of K candidates against one object cloud (world frame), in each candidate's grasp
    frame ``T_base_grasp`` (see `grasp_frames`); ``workers`` threads for the
    nearest-neighbour queries (in the calling thread only: concurrent requests each keep
    their own count). With ``q_closing`` [K, n] (e.g. the squeeze target
    q_full + (q_full - q_preshape) the harness closes toward), ``closing`` holds where each
    contact's hand point goes from q_full to it."""
    T = np.asarray(T_world_base, np.float64)
    K = len(T)
    obj_p = np.asarray(object_points_m, np.float64)
    obj_n = np.asarray(object_normals, np.float64)
    feats = np.zeros((K, max_contacts, 12), np.float32)
    mask = np.zeros((K, max_contacts), bool)
    T_bg = np.asarray(T_base_grasp, np.float64)
    T_wg = T @ T_bg
    up = T_wg[:, 2, :3].astype(np.float32)  # R_world_grasp^T e_z: row 2 of R_world_grasp
    obj_g = object_in_grasp(T_wg, obj_p)
    closing = None if q_closing is None else np.zeros((K, max_contacts, 3), np.float32)
    if K == 0 or len(obj_p) == 0:
        return HoiBatch(feats, mask, np.zeros(K, np.int32), up, obj_g, closing)
    # leaves of 16: faster queries here than 8, 32 or 64
    tree = KDTree(np.ascontiguousarray(obj_p), leafsize=16)
    T_base_link = hand.link_poses(np.asarray(q_full), hand.geom_links)  # [K, L, 4, 4]
    T_world_link = T[:, None] @ T_base_link
    # Most of the hand of most candidates is nowhere near the object. Bounding spheres skip it
    # coarse to fine, before any per-point work: (candidate, link), then (candidate, patch).
    pt = hand.surface_patches()
    L = T_base_link.shape[1]
    k0, l0 = np.repeat(np.arange(K), L), np.tile(np.arange(L), K)
    k_l, l_l, d_l = _near(tree, T_world_link, k0, l0, pt.link_centre[l0],
                          pt.link_radius_m[l0] + delta_d_m, l0, workers)
    # Triangle inequality, exact: a patch (point) cannot reach the object when its enclosing
    # link's (patch's) centre clears the object by more than its offset from that centre
    # plus its reach -- dropped before its own query.
    pair, q = _expand(pt.link_patch_start, l_l)
    near = d_l[pair] - pt.patch_offset_m[q] <= pt.radius_m[q] + delta_d_m
    pair, q = pair[near], q[near]
    k_q, q_q, d_q = _near(tree, T_world_link, k_l[pair], pt.link[q], pt.centre[q],
                          pt.radius_m[q] + delta_d_m, q, workers)
    pair, within = _expand(pt.start, q_q)
    near = d_q[pair] - pt.point_offset_m[within] <= delta_d_m
    pair, within = pair[near], within[near]
    p_all = pt.point_order[within]
    k_all = k_q[pair]
    Tw = T_world_link[k_all, hand.surface_link_index[p_all], :3]  # [n, 3, 4]: R | t rows only
    pts_w = np.einsum("nij,nj->ni", Tw[:, :, :3], hand.surface_xyz_link[p_all]) + Tw[:, :, 3]
    dist, o_idx = _query(tree, pts_w, delta_d_m, workers)
    hit = np.flatnonzero(np.isfinite(dist))
    if not len(hit):
        return HoiBatch(feats, mask, np.zeros(K, np.int32), up, obj_g, closing)
    k_idx, p_idx, o_hit, d_hit = k_all[hit], p_all[hit], o_idx[hit], dist[hit]
    # One pair per (candidate, object point): the nearest hand point that reached it. Pairs
    # are ordered by a fixed random rank of the object point, so the max_contacts kept are a
    # uniform subset whatever order the cloud comes in (a depth image's is row by row).
    rank = np.random.default_rng(0).permutation(len(obj_p))
    # = np.lexsort((d_hit, rank[o_hit], k_idx)) as one sort of one int64 key, the distance
    # (< delta_d_m) in every low bit the (candidate, point) part leaves free: ~1e-13 m steps
    # for 512 candidates on 6,000 points, 4x faster than the lexsort.
    steps = np.int64(1) << (62 - int(np.ceil(np.log2(K * len(obj_p) + 1))))
    key = (k_idx.astype(np.int64) * len(obj_p) + rank[o_hit]) * steps + np.minimum(
        d_hit / delta_d_m * steps, steps - 1).astype(np.int64)
    order = np.argsort(key, kind="stable")  # ties (coincident hand points): first sampled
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
    R_gw = np.swapaxes(T_wg[k_s, :3, :3], 1, 2)  # world -> grasp rotation per pair
    po = np.einsum("nij,nj->ni", R_gw, obj_p[o_s] - T_wg[k_s, :3, 3])
    no = np.einsum("nij,nj->ni", R_gw, obj_n[o_s])
    # Grasp <- link once per (candidate, link), not once per pair: K x L < pairs.
    T_grasp_base = np.linalg.inv(T_bg)[:, None]
    link_s, xyz_s = hand.surface_link_index[p_s], hand.surface_xyz_link[p_s]

    def hand_points(T_base_link_q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Grasp-frame (R, p) of each kept pair's hand point, links at T_base_link_q."""
        T_gl = (T_grasp_base @ T_base_link_q)[k_s, link_s, :3]  # [n, 3, 4]
        return T_gl[:, :, :3], np.einsum("nij,nj->ni", T_gl[:, :, :3], xyz_s) + T_gl[:, :, 3]

    R_gl, ph = hand_points(T_base_link)
    nh = np.einsum("nij,nj->ni", R_gl, hand.surface_normal_link[p_s])
    feats[k_s, slot] = np.concatenate([po, no, ph, nh], axis=1)
    mask[k_s, slot] = True
    if closing is not None:
        closing[k_s, slot] = hand_points(
            hand.link_poses(np.asarray(q_closing), hand.geom_links))[1] - ph
    return HoiBatch(feats, mask, counts, up, obj_g, closing)
