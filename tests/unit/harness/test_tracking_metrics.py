"""MotionGrasp's grasp-tracking metrics: the 10 cm / 30° gate, CLEAR counts with id keeping and
switches, MGTA, ground truth carried by the object's motion, and the pose errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim_harness.tracking_metrics import (
    MATCH_ROTATION_DEG,
    MATCH_TRANSLATION_M,
    ClearCounts,
    FrameGrasps,
    clear_counts,
    ground_truth_grasps,
    identity_errors,
    mean_identity_errors,
    mean_mgta,
    pose_errors,
    rotation_distance_deg,
)


def _pose(xyz: tuple[float, float, float], rotvec_deg: tuple[float, float, float] = (0, 0, 0),
          ) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(np.radians(rotvec_deg)).as_matrix()
    T[:3, 3] = xyz
    return T


def _frame(ids: list[int], poses: list[np.ndarray]) -> FrameGrasps:
    return FrameGrasps(np.array(ids), np.array(poses).reshape(-1, 4, 4))


def _moving_truth(n_frames: int, n_grasps: int = 2) -> list[FrameGrasps]:
    """Grasps 0.5 m apart, each drifting 1 cm and turning 2° per frame."""
    return [_frame(list(range(n_grasps)),
                   [_pose((0.5 * g + 0.01 * k, 0.0, 0.1), (0.0, 0.0, 2.0 * k))
                    for g in range(n_grasps)])
            for k in range(n_frames)]


def test_the_thresholds_are_the_benchmarks() -> None:
    assert MATCH_TRANSLATION_M == 0.10
    assert MATCH_ROTATION_DEG == 30.0


def test_perfect_predictions_score_one_with_zero_error() -> None:
    truth = _moving_truth(5, n_grasps=3)
    pred = [FrameGrasps(f.ids.copy(), f.T_world_grasp.copy()) for f in truth]
    counts = clear_counts(pred, truth)
    assert counts == ClearCounts(tp=15, fn=0, fp=0, idsw=0, gt=15)
    assert counts.mgta == 1.0
    e_t, e_r = identity_errors(pred, truth)
    assert e_t.shape == e_r.shape == (15,)
    np.testing.assert_array_equal(e_t, 0.0)
    np.testing.assert_array_equal(e_r, 0.0)
    assert mean_identity_errors([(e_t, e_r)]) == (0.0, 0.0)


def test_a_prediction_just_outside_the_translation_gate_is_a_miss_and_a_false_positive() -> None:
    truth = [_frame([0], [_pose((0.2, 0.1, 0.3))])]
    far = clear_counts([_frame([0], [_pose((0.31, 0.1, 0.3))])], truth)  # 0.11 m
    assert (far.tp, far.fn, far.fp, far.idsw) == (0, 1, 1, 0)
    assert far.mgta == -1.0
    near = clear_counts([_frame([0], [_pose((0.29, 0.1, 0.3))])], truth)  # 0.09 m
    assert (near.tp, near.fn, near.fp) == (1, 0, 0)


@pytest.mark.parametrize(("turn_deg", "matched"), [(29.0, True), (31.0, False)])
def test_the_rotation_gate_is_30_degrees(turn_deg: float, matched: bool) -> None:
    base = _pose((0.0, 0.0, 0.5), (10.0, -20.0, 5.0))
    turned = base.copy()
    turned[:3, :3] = Rotation.from_rotvec(np.radians(turn_deg) * np.array([0.6, 0.0, 0.8])
                                          ).as_matrix() @ base[:3, :3]
    counts = clear_counts([_frame([7], [turned])], [_frame([3], [base])])
    assert (counts.tp, counts.fn, counts.fp) == ((1, 0, 0) if matched else (0, 1, 1))


def test_swapping_two_prediction_ids_counts_two_switches_and_keeps_every_match() -> None:
    truth = _moving_truth(6)
    pred = []
    for k, f in enumerate(truth):
        ids = [10, 11] if k < 3 else [11, 10]  # from frame 3 the tracker swaps its ids
        pred.append(_frame(ids, list(f.T_world_grasp)))
    counts = clear_counts(pred, truth)
    assert (counts.tp, counts.fn, counts.fp, counts.idsw) == (12, 0, 0, 2)
    assert counts.mgta == pytest.approx((12 - 2) / 12)


def test_a_kept_id_wins_over_a_closer_newcomer() -> None:
    g = _pose((0.0, 0.0, 0.0))
    truth = [_frame([0], [g]), _frame([0], [g])]
    pred = [_frame([1], [g]),
            _frame([1, 2], [_pose((0.05, 0.0, 0.0)), g])]  # id 1 drifts but stays in the gate
    counts = clear_counts(pred, truth)
    assert (counts.tp, counts.fp, counts.idsw) == (2, 1, 0)
    # once id 1 leaves the gate, the newcomer takes over: one switch
    pred[1] = _frame([1, 2], [_pose((0.15, 0.0, 0.0)), g])
    counts = clear_counts(pred, truth)
    assert (counts.tp, counts.fp, counts.idsw) == (2, 1, 1)


def test_a_switch_is_against_the_last_match_even_across_a_gap() -> None:
    g0, g1 = _pose((0.1, 0.2, 0.3)), _pose((0.9, 0.2, 0.3))
    truth = [_frame([0, 1], [g0, g1])] * 3
    gap = _frame([8], [g1])  # frame 1: grasp 0 lost, grasp 1 still tracked

    def counts(id_after_gap: int) -> ClearCounts:
        return clear_counts([_frame([5, 8], [g0, g1]), gap,
                             _frame([id_after_gap, 8], [g0, g1])], truth)

    back = counts(5)
    assert (back.tp, back.fn, back.fp, back.idsw) == (5, 1, 0, 0)
    other = counts(6)
    assert (other.tp, other.fn, other.fp, other.idsw) == (5, 1, 0, 1)


def test_matching_takes_as_many_gated_pairs_as_possible() -> None:
    # A is far cheaper for GT 0 than B, but A is the only prediction GT 1 can have
    truth = [_frame([0, 1], [_pose((0.0, 0.0, 0.0)), _pose((0.1, 0.0, 0.0))])]
    pred = [_frame([20, 21], [_pose((0.001, 0.0, 0.0)), _pose((-0.09, 0.0, 0.0))])]
    counts = clear_counts(pred, truth)
    assert (counts.tp, counts.fn, counts.fp) == (2, 0, 0)


def test_a_spurious_prediction_is_a_false_positive() -> None:
    truth = _moving_truth(4)
    pred = [_frame([0, 1, 99], [*f.T_world_grasp, _pose((5.0, 5.0, 5.0))]) for f in truth]
    counts = clear_counts(pred, truth)
    assert (counts.tp, counts.fn, counts.fp, counts.idsw) == (8, 0, 4, 0)
    assert counts.mgta == pytest.approx((8 - 4) / 8)


def test_empty_frames_count_misses_and_false_positives() -> None:
    g = _pose((0.0, 0.0, 0.0))
    truth = [_frame([0], [g]), FrameGrasps.empty(), FrameGrasps.empty(), _frame([0], [g])]
    pred = [FrameGrasps.empty(), _frame([4], [g]), FrameGrasps.empty(), _frame([4], [g])]
    counts = clear_counts(pred, truth)
    assert counts == ClearCounts(tp=1, fn=1, fp=1, idsw=0, gt=2)
    assert counts.mgta == pytest.approx((1 - 1) / 2)
    assert clear_counts([], []) == ClearCounts(0, 0, 0, 0, 0)


def test_mismatched_lengths_name_the_arguments() -> None:
    truth = _moving_truth(3)
    with pytest.raises(ValueError, match=r"predictions has 2 frames but ground_truth has 3"):
        clear_counts(truth[:2], truth)
    with pytest.raises(ValueError, match=r"predictions.*ground_truth"):
        identity_errors(truth, truth[:1])


def test_frame_grasps_rejects_bad_shapes_and_duplicate_ids() -> None:
    with pytest.raises(ValueError, match="T_world_grasp"):
        FrameGrasps(np.array([0]), np.eye(4))
    with pytest.raises(ValueError, match="unique"):
        FrameGrasps(np.array([1, 1]), np.stack([np.eye(4)] * 2))
    with pytest.raises(ValueError, match="2 ids but 1 poses"):
        FrameGrasps(np.array([1, 2]), np.eye(4)[None])


def test_mean_mgta_averages_sequences_not_frames() -> None:
    long_good = ClearCounts(tp=100, fn=0, fp=0, idsw=0, gt=100)
    short_bad = ClearCounts(tp=0, fn=2, fp=0, idsw=0, gt=2)
    assert mean_mgta([long_good, short_bad]) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="sequences"):
        mean_mgta([])


def test_ground_truth_moves_rigidly_with_the_object() -> None:
    # the object, at (0.2, 0, 0), turns 90° about world z through the world origin and then
    # shifts by (0.1, 0, 0); its grasps go along
    T_obj_0 = np.eye(4)
    T_obj_0[:3, 3] = (0.2, 0.0, 0.0)
    motion = np.array([[0.0, -1.0, 0.0, 0.1],
                       [1.0, 0.0, 0.0, 0.0],
                       [0.0, 0.0, 1.0, 0.0],
                       [0.0, 0.0, 0.0, 1.0]])
    T_obj_t = motion @ T_obj_0
    g0 = np.stack([np.eye(4), np.eye(4)])
    g0[0, :3, 3] = (0.3, 0.0, 0.05)
    g0[1, :3, :3] = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]  # 90° about x
    g0[1, :3, 3] = (0.2, 0.1, 0.0)
    expected = np.stack([np.eye(4), np.eye(4)])
    expected[0, :3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    expected[0, :3, 3] = (0.1, 0.3, 0.05)
    expected[1, :3, :3] = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    expected[1, :3, 3] = (0.0, 0.2, 0.0)
    got = ground_truth_grasps(T_obj_0, T_obj_t, g0)
    assert got.shape == (2, 4, 4)
    np.testing.assert_allclose(got, expected, atol=1e-12)
    with pytest.raises(ValueError, match="T_world_grasp_0"):
        ground_truth_grasps(T_obj_0, T_obj_t, g0[0])


def test_rotation_distance_of_a_half_turn_is_180_degrees() -> None:
    half_x = np.diag([1.0, -1.0, -1.0])
    assert rotation_distance_deg(np.eye(3), half_x) == pytest.approx(180.0)
    assert rotation_distance_deg(np.eye(3), np.eye(3)) == 0.0
    rng = np.random.default_rng(0)
    R = Rotation.random(50, random_state=rng)
    turn = Rotation.from_rotvec(np.radians(rng.uniform(0, 179, 50))[:, None]
                                * Rotation.random(50, random_state=rng).apply([0, 0, 1]))
    np.testing.assert_allclose(rotation_distance_deg((turn * R).as_matrix(), R.as_matrix()),
                               np.degrees(turn.magnitude()), atol=1e-6)
    # the evaluator's acos definition, to its own (~1e-6°) precision; identical reads exactly 0
    A, B = R.as_matrix(), Rotation.random(50, random_state=rng).as_matrix()
    trace = np.trace(A @ np.swapaxes(B, -1, -2), axis1=-2, axis2=-1)
    np.testing.assert_allclose(rotation_distance_deg(A, B),
                               np.degrees(np.arccos(np.clip((trace - 1) / 2, -1, 1))), atol=1e-5)
    np.testing.assert_array_equal(rotation_distance_deg(A, A), 0.0)


def test_pose_errors_broadcast_and_measure_each_part() -> None:
    preds = np.stack([_pose((0.03, 0.04, 0.0), (0.0, 0.0, 20.0))] * 3)  # [3, 4, 4]
    gts = np.stack([_pose((0.0, 0.0, 0.0))] * 2)  # [2, 4, 4]
    e_t, e_r = pose_errors(preds[None, :], gts[:, None])
    assert e_t.shape == e_r.shape == (2, 3)
    np.testing.assert_allclose(e_t, 0.05)
    np.testing.assert_allclose(e_r, 20.0)
    e_t1, e_r1 = pose_errors(preds, gts[0])
    assert e_t1.shape == e_r1.shape == (3,)
    assert mean_identity_errors([(e_t1, e_r1), (np.zeros(1), np.zeros(1))]) == pytest.approx(
        (2.5, 10.0))
    assert np.isnan(mean_identity_errors([(np.zeros(0), np.zeros(0))])[0])
