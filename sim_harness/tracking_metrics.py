"""Grasp-tracking metrics of MotionGrasp's public evaluator (TrackEval CLEAR MOT, renamed MGTA).

A tracker follows grasps on a moving object; each frame it reports grasp poses with track ids.
The ground truth of a grasp is its first-frame pose carried along by the object's motion:
``g_t = T_obj(t) · T_obj(0)^-1 · g_0``. A prediction matches a ground-truth grasp iff it is
within ``MATCH_TRANSLATION_M`` *and* ``MATCH_ROTATION_DEG`` of it; CLEAR counts (TP, FN, FP,
IDSW) are accumulated over one sequence's frames and give
``MGTA = (TP − FP − IDSW) / max(1, TP + FN)``; the benchmark averages MGTA over sequences.

Poses are 4x4 homogeneous matrices in the world frame, translations in metres.
Pure numpy/scipy: usable from offline evaluation without the simulator.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

MATCH_TRANSLATION_M = 0.10
"""A prediction farther than this (m) from a ground-truth grasp never matches it."""
MATCH_ROTATION_DEG = 30.0
"""A prediction turned more than this (degrees) from a ground-truth grasp never matches it."""
ROTATION_COST_M_PER_RAD = 0.1
"""Assignment cost weight: one radian of rotation costs as much as 10 cm of translation.
It only breaks ties among gated pairs; the gate and the number of matches decide first."""


def rotation_distance_deg(R_a: np.ndarray, R_b: np.ndarray) -> np.ndarray:
    """Geodesic angle (degrees, in [0, 180]) between rotations [..., 3, 3] (broadcast).

    The evaluator's ``acos(clip((trace(R_a R_b^T) − 1) / 2, −1, 1))``, computed from the half
    angle instead: ``‖R_a − R_b‖_F = 2√2 sin(θ/2)`` and ``1 + trace = 4 cos²(θ/2)``. Equal for
    rotation matrices, but acos loses ~1e-6° near 0° (identical poses would not read 0), where
    grasp errors live. (MotionGrasp's own GraspDist clips the trace to [1, 3], saturating at
    90°; no match at a 30° gate changes, and the errors here are not saturated.)"""
    R_a = np.asarray(R_a, dtype=np.float64)
    R_b = np.asarray(R_b, dtype=np.float64)
    diff = R_a - R_b
    sin_half = np.sqrt(np.sum(diff * diff, axis=(-2, -1)) / 8.0)
    trace = np.sum(R_a * R_b, axis=(-2, -1))  # trace(A B^T) = Σ_ij A_ij B_ij
    cos_half = np.sqrt(np.maximum(1.0 + trace, 0.0) / 4.0)
    return np.degrees(2.0 * np.arctan2(sin_half, cos_half))


def pose_errors(T_pred: np.ndarray, T_gt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Translation error (m) and rotation error (degrees) between poses [..., 4, 4] (broadcast).

    Returns ``(e_trans_m, e_rot_deg)``, each of the broadcast batch shape."""
    T_pred = np.asarray(T_pred, dtype=np.float64)
    T_gt = np.asarray(T_gt, dtype=np.float64)
    e_trans_m = np.linalg.norm(T_pred[..., :3, 3] - T_gt[..., :3, 3], axis=-1)
    return e_trans_m, rotation_distance_deg(T_pred[..., :3, :3], T_gt[..., :3, :3])


def ground_truth_grasps(T_world_object_0: np.ndarray, T_world_object_t: np.ndarray,
                        T_world_grasp_0: np.ndarray) -> np.ndarray:
    """Where grasps [G, 4, 4] given at frame 0 are at frame t: they move rigidly with the object.

    ``g_t = T_obj(t) · T_obj(0)^-1 · g_0`` with object poses [4, 4]; returns [G, 4, 4]."""
    T0 = np.asarray(T_world_object_0, dtype=np.float64)
    Tt = np.asarray(T_world_object_t, dtype=np.float64)
    g0 = np.asarray(T_world_grasp_0, dtype=np.float64)
    for name, T in (("T_world_object_0", T0), ("T_world_object_t", Tt)):
        if T.shape != (4, 4):
            raise ValueError(f"{name} must be [4, 4], got {list(T.shape)}")
    if g0.ndim != 3 or g0.shape[1:] != (4, 4):
        raise ValueError(f"T_world_grasp_0 must be [G, 4, 4], got {list(g0.shape)}")
    return (Tt @ np.linalg.inv(T0)) @ g0


@dataclass
class FrameGrasps:
    """The grasps of one frame: track ids int64 [G] (unique) and world poses float64 [G, 4, 4]."""

    ids: np.ndarray
    T_world_grasp: np.ndarray

    def __post_init__(self) -> None:
        self.ids = np.asarray(self.ids, dtype=np.int64).reshape(-1)
        T = np.asarray(self.T_world_grasp, dtype=np.float64)
        if T.size == 0:
            T = T.reshape(0, 4, 4)
        if T.ndim != 3 or T.shape[1:] != (4, 4):
            raise ValueError(f"T_world_grasp must be [G, 4, 4], got {list(T.shape)}")
        if len(T) != len(self.ids):
            raise ValueError(f"{len(self.ids)} ids but {len(T)} poses in T_world_grasp")
        if len(np.unique(self.ids)) != len(self.ids):
            raise ValueError(f"ids must be unique within a frame, got {self.ids.tolist()}")
        self.T_world_grasp = T

    @classmethod
    def empty(cls) -> FrameGrasps:
        """A frame with no grasps (nothing predicted, or no ground truth visible)."""
        return cls(np.zeros(0, dtype=np.int64), np.zeros((0, 4, 4)))

    def __len__(self) -> int:
        return len(self.ids)


@dataclass
class ClearCounts:
    """CLEAR MOT counts of one sequence, summed over its frames; ``gt`` = GT grasps present."""

    tp: int
    fn: int
    fp: int
    idsw: int
    gt: int

    @property
    def mgta(self) -> float:
        """Multi-grasp tracking accuracy, ``(TP − FP − IDSW) / max(1, TP + FN)``; ≤ 1."""
        return (self.tp - self.fp - self.idsw) / max(1, self.tp + self.fn)


def _lookup(query: np.ndarray, keys: np.ndarray, values: np.ndarray,
            ) -> tuple[np.ndarray, np.ndarray]:
    """``values[k]`` for each query equal to unique ``keys[k]``: (values [Q], found mask [Q])."""
    if len(keys) == 0:
        return np.zeros(len(query), dtype=values.dtype), np.zeros(len(query), dtype=bool)
    order = np.argsort(keys)
    pos = np.minimum(np.searchsorted(keys[order], query), len(keys) - 1)
    found = keys[order][pos] == query
    return values[order][pos], found


def _check_lengths(predictions: Sequence[FrameGrasps], ground_truth: Sequence[FrameGrasps],
                   ) -> None:
    if len(predictions) != len(ground_truth):
        raise ValueError(f"predictions has {len(predictions)} frames but ground_truth has "
                         f"{len(ground_truth)}: frame k of each must be the same instant")


def clear_counts(predictions: Sequence[FrameGrasps], ground_truth: Sequence[FrameGrasps],
                 max_translation_m: float = MATCH_TRANSLATION_M,
                 max_rotation_deg: float = MATCH_ROTATION_DEG) -> ClearCounts:
    """One sequence: frame k of predictions against frame k of ground truth.

    Per frame, as TrackEval's CLEAR: a GT grasp matched to prediction id P in the previous
    frame keeps P if that pair still passes the gate (both thresholds, inclusive); the rest
    are assigned by Hungarian matching over gated pairs, maximising the number of matches
    first and then minimising ``e_trans_m + ROTATION_COST_M_PER_RAD · e_rot_rad``.
    TP = matches, FN = GT − matches, FP = predictions − matches, and IDSW counts each GT
    matched to a different prediction id than the last time it was matched (any earlier
    frame, gaps allowed)."""
    _check_lengths(predictions, ground_truth)
    tp = fn = fp = idsw = gt = 0
    # the previous frame's matches (for keeping ids) and each GT's last match ever (for IDSW)
    prev_gt = prev_pred = last_gt = last_pred = np.zeros(0, dtype=np.int64)
    for pred, truth in zip(predictions, ground_truth, strict=True):
        n_gt, n_pred = len(truth), len(pred)
        gt += n_gt
        if n_gt == 0 or n_pred == 0:
            fn += n_gt
            fp += n_pred
            prev_gt = prev_pred = np.zeros(0, dtype=np.int64)
            continue
        e_t, e_r = pose_errors(pred.T_world_grasp[None, :], truth.T_world_grasp[:, None])
        gate = (e_t <= max_translation_m) & (e_r <= max_rotation_deg)  # [G, P]
        cost = e_t + ROTATION_COST_M_PER_RAD * np.radians(e_r)

        # keep last frame's pairs that still pass the gate: ≤ 1 per row and column
        prev_id, had = _lookup(truth.ids, prev_gt, prev_pred)
        keep = had[:, None] & (pred.ids[None, :] == prev_id[:, None]) & gate
        kept_rows, kept_cols = np.nonzero(keep)

        # Hungarian on the rest; a penalty above any sum of gated costs makes it take as
        # many gated pairs as possible (like TrackEval's score 0) before it minimises cost
        free_rows = np.flatnonzero(~keep.any(axis=1))
        free_cols = np.flatnonzero(~keep.any(axis=0))
        sub_gate = gate[np.ix_(free_rows, free_cols)]
        new_rows = new_cols = np.zeros(0, dtype=np.int64)
        if sub_gate.any():
            sub_cost = cost[np.ix_(free_rows, free_cols)]
            penalty = 1.0 + min(sub_gate.shape) * float(sub_cost[sub_gate].max())
            r, c = linear_sum_assignment(np.where(sub_gate, sub_cost, penalty))
            ok = sub_gate[r, c]
            new_rows, new_cols = free_rows[r[ok]], free_cols[c[ok]]

        gt_ids = truth.ids[np.concatenate([kept_rows, new_rows])]
        pred_ids = pred.ids[np.concatenate([kept_cols, new_cols])]
        n_match = len(gt_ids)
        tp += n_match
        fn += n_gt - n_match
        fp += n_pred - n_match

        last_id, seen = _lookup(gt_ids, last_gt, last_pred)
        idsw += int(np.count_nonzero(seen & (last_id != pred_ids)))
        stale = ~np.isin(last_gt, gt_ids)
        last_gt = np.concatenate([last_gt[stale], gt_ids])
        last_pred = np.concatenate([last_pred[stale], pred_ids])
        prev_gt, prev_pred = gt_ids, pred_ids
    return ClearCounts(tp=tp, fn=fn, fp=fp, idsw=idsw, gt=gt)


def mean_mgta(sequences: Sequence[ClearCounts]) -> float:
    """The benchmark score: MGTA of each sequence, averaged over sequences (not pooled)."""
    if len(sequences) == 0:
        raise ValueError("sequences is empty: no MGTA to average")
    return float(np.mean([s.mgta for s in sequences]))


def identity_errors(predictions: Sequence[FrameGrasps], ground_truth: Sequence[FrameGrasps],
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Pose errors where a grasp's identity is known (prediction id == GT id), ungated.

    Returns ``(e_trans_m [N], e_rot_deg [N])`` over all such (frame, grasp) pairs of one
    sequence, frame by frame."""
    _check_lengths(predictions, ground_truth)
    e_t: list[np.ndarray] = []
    e_r: list[np.ndarray] = []
    for pred, truth in zip(predictions, ground_truth, strict=True):
        _, i_pred, i_gt = np.intersect1d(pred.ids, truth.ids, return_indices=True)
        t, r = pose_errors(pred.T_world_grasp[i_pred], truth.T_world_grasp[i_gt])
        e_t.append(t)
        e_r.append(r)
    if not e_t:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(e_t), np.concatenate(e_r)


def mean_identity_errors(sequences: Sequence[tuple[np.ndarray, np.ndarray]],
                         ) -> tuple[float, float]:
    """Benchmark ``(e_trans_cm, e_rot_deg)`` from per-sequence :func:`identity_errors`.

    Each sequence's mean over its grasps and frames, then the mean over sequences (so long
    sequences don't dominate, like :func:`mean_mgta`); sequences without a known identity are
    skipped. NaN if none has one."""
    means = np.array([(np.mean(t), np.mean(r)) for t, r in sequences if len(t) > 0])
    if len(means) == 0:
        return float("nan"), float("nan")
    e_trans_m, e_rot_deg = means.mean(axis=0)
    return float(e_trans_m * 100.0), float(e_rot_deg)
