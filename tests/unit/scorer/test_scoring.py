"""A request split over idle cores scores exactly as it would whole, in request order."""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest

from services.hands.registry import load_hand
from services.scorer.hoi import extract_hoi, grasp_frames
from services.scorer.model import SERVED_WEIGHTS, load_model
from services.scorer.scoring import MIN_PART_CANDIDATES, PartScheduler, score_candidates
from services.scorer.train import predict
from tests.boxes import box_surface
from tests.helpers import ROOT

GRASPS = json.loads((ROOT / "tests" / "data" / "dh3_box_grasps.json").read_text())


def _candidates(n: int) -> tuple:
    """n jittered copies of the fixture's two box grasps: some touch more, some not at all."""
    hand = load_hand(GRASPS["hand"])
    pts, nrm = box_surface(2 * np.array(GRASPS["box_half_extents_m"]), spacing_m=0.003)
    rng = np.random.default_rng(0)
    base = [GRASPS["stable"], GRASPS["unstable"]]
    pick = rng.integers(0, 2, n)
    T = np.array([base[i]["T_world_base"] for i in pick])
    T[:, :3, 3] += rng.normal(scale=0.01, size=(n, 3))
    T[::5, :3, 3] += [0.3, 0.0, 0.2]  # every fifth far away: no contacts
    q = np.array([base[i]["q_full"] for i in pick])
    frames = grasp_frames(hand, [base[i]["grasp_type"] for i in pick],
                          np.array([base[i]["width_m"] for i in pick]))
    return hand, T, q, frames, pts, nrm


def test_a_split_request_scores_as_the_whole_one_in_request_order() -> None:
    model = load_model(SERVED_WEIGHTS)
    hand, T, q, frames, pts, nrm = _candidates(3 * MIN_PART_CANDIDATES + 7)
    hoi = extract_hoi(hand, T, q, frames, pts, nrm)
    whole = predict(model, hoi.channels(), hoi.mask, hoi.up_grasp, hoi.object_grasp,
                    hoi.counts)
    scheduler = PartScheduler(3)
    try:
        with scheduler.request() as parts:
            assert parts == 3
            beta, counts = score_candidates(model, hand, T, q, frames, pts, nrm, parts=parts,
                                            scheduler=scheduler)
    finally:
        scheduler.shutdown()
    np.testing.assert_array_equal(counts, hoi.counts)
    assert (counts[::5] == 0).all() and (counts > 0).sum() > 100
    np.testing.assert_allclose(beta, whole, atol=1e-5)
    assert len(np.unique(np.round(beta, 3))) > 20  # distinct scores: the order is tested


def test_a_small_request_runs_whole_without_the_pool() -> None:
    model = load_model(SERVED_WEIGHTS)
    hand, T, q, frames, pts, nrm = _candidates(2 * MIN_PART_CANDIDATES - 1)

    class NoPool:
        def map(self, *args):
            raise AssertionError("fewer than two parts' worth of candidates was split")

    scheduler = PartScheduler(1)
    scheduler.pool = NoPool()
    beta, counts = score_candidates(model, hand, T, q, frames, pts, nrm, parts=4,
                                    scheduler=scheduler)
    assert beta.shape == counts.shape == (len(T),)


def test_parts_are_the_workers_share_of_the_requests_in_flight() -> None:
    scheduler = PartScheduler(2)
    try:
        with scheduler.request() as alone, scheduler.request() as second:
            assert (alone, second) == (2, 1)
        with pytest.raises(RuntimeError), scheduler.request():
            raise RuntimeError("a request that fails still leaves the flight")
        with scheduler.request() as again:
            assert again == 2
        seen: list[int] = []
        barrier = threading.Barrier(3)

        def client() -> None:
            with scheduler.request() as parts:
                barrier.wait()
                seen.append(parts)
                barrier.wait()

        threads = [threading.Thread(target=client) for _ in range(3)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert sorted(seen) == [1, 1, 1] or sorted(seen) == [1, 1, 2]
        with scheduler.request() as last:
            assert last == 2
    finally:
        scheduler.shutdown()
    with pytest.raises(ValueError, match="at least 1"):
        PartScheduler(0)
