"""HOI extraction: contacts appear where the hand touches the object, on both closing sides."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from services.hands.registry import load_hand
from services.mapper.core import CGRs, MapperConstraints, MapperOptions, map_grasps
from services.scorer.hoi import extract_hoi, grasp_frames
from tests.boxes import box_surface


def test_parallel_grasp_on_a_box_touches_both_faces_and_air_touches_nothing() -> None:
    hand = load_hand("parallel")
    size = np.array([0.04, 0.06, 0.08])
    pts, nrm = box_surface(size, spacing_m=0.002)
    cgr = CGRs(np.array([[-0.02, 0.0, 0.06]]), np.array([[0.0, 0.0, -1.0]]),
               np.array([[1.0, 0.0, 0.0]]), np.array([0.04]), np.array([1.0]))
    m = map_grasps(cgr, hand, constraints=MapperConstraints(),
                   options=MapperOptions(depths_m=np.array([0.0]), check_collisions=False))
    T = np.concatenate([m.T_world_base, m.T_world_base])
    T[1, 2, 3] += 0.2  # the same grasp 20 cm above the box
    frames = grasp_frames(hand, [m.grasp_type_names[m.grasp_type_index[0]]] * 2,
                          np.array([0.04, 0.04]))
    hoi = extract_hoi(hand, T, np.concatenate([m.q_full, m.q_full]), frames, pts, nrm)
    assert hoi.counts[0] > 10 and hoi.counts[1] == 0
    contacts = hoi.features[0][hoi.mask[0]]
    # Object normals of the contacts face the two fingers: +x and -x in the world, and the
    # same in the grasp frame, whose x is the closing direction whatever the hand.
    n_world = contacts[:, 3:6] @ (m.T_world_base[0] @ frames[0])[:3, :3].T
    assert (n_world[:, 0] > 0.9).any() and (n_world[:, 0] < -0.9).any()
    assert (contacts[:, 3] > 0.9).any() and (contacts[:, 3] < -0.9).any()
    # The grasp frame's origin lies between the contact sides: contacts straddle x = 0.
    assert contacts[:, 0].min() < -0.015 and contacts[:, 0].max() > 0.015
    # Each contact's hand point is within delta_d of its object point.
    assert np.linalg.norm(contacts[:, 0:3] - contacts[:, 6:9], axis=1).max() < 0.01


def test_object_context_is_the_cloud_centroid_and_extent_in_each_grasp_frame() -> None:
    from services.scorer.hoi import object_in_grasp

    rng = np.random.default_rng(0)
    half = np.array([0.05, 0.02, 0.01])
    cloud = rng.uniform(-half, half, (4000, 3)) + np.array([0.3, 0.0, 0.1])
    T = np.tile(np.eye(4), (2, 1, 1))
    T[1, :3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # grasp x = world y
    T[:, :3, 3] = [0.3, 0.0, 0.0]
    out = object_in_grasp(T, cloud)
    assert np.allclose(out[0, :3], [0, 0, 0.1], atol=2e-3)
    assert np.allclose(out[1, :3], [0, 0, 0.1], atol=2e-3)
    # uniform on [-a, a]: RMS a / sqrt(3); the turned frame swaps the x and y extents
    assert np.allclose(out[0, 3:], half / np.sqrt(3), rtol=0.05)
    assert np.allclose(out[1, 3:], half[[1, 0, 2]] / np.sqrt(3), rtol=0.05)


def test_contacts_match_the_brute_force_definition_over_every_hand_object_pair() -> None:
    """The culled, sorted extraction equals the definition computed over all pairs: every
    hand point within delta_d picks its nearest object point, and each (candidate, object
    point) keeps the nearest hand point that picked it."""
    from services.scorer.hoi import DELTA_D_M

    hand = load_hand("dh3")
    rng = np.random.default_rng(3)
    pts, nrm = box_surface(np.array([0.05, 0.07, 0.10]), spacing_m=0.004)
    # Jitter within each face: no two object points coincide (box edges repeat them), so
    # "nearest" has one answer.
    pts = pts + rng.uniform(-0.001, 0.001, pts.shape) * (1.0 - np.abs(nrm))
    K = 6
    T = np.tile(np.eye(4), (K, 1, 1))
    T[:, :3, :3] = Rotation.random(K, random_state=3).as_matrix()
    T[:, :3, 3] = rng.uniform([-0.06, -0.06, 0.0], [0.06, 0.06, 0.15], (K, 3))
    q = rng.uniform(hand.q_lower, hand.q_upper, (K, len(hand.q_lower)))
    frames = np.tile(np.eye(4), (K, 1, 1))
    hoi = extract_hoi(hand, T, q, frames, pts, nrm, max_contacts=4096)
    hp, hn, _ = hand.surface_points_at(q)  # base frame
    hp_w = np.einsum("kij,kpj->kpi", T[:, :3, :3], hp) + T[:, None, :3, 3]
    d = np.linalg.norm(hp_w[:, :, None] - pts[None, None], axis=-1)  # [K, P, O]
    assert hoi.counts.sum() > 20  # the poses do touch the box
    for k in range(K):
        nearest_o, dist = d[k].argmin(axis=1), d[k].min(axis=1)
        expected = {}
        for p in np.flatnonzero(dist < DELTA_D_M):
            o = nearest_o[p]
            if o not in expected or dist[p] < dist[expected[o]]:
                expected[o] = p
        assert hoi.counts[k] == len(expected)
        got = hoi.features[k][hoi.mask[k]]
        R, t = T[k, :3, :3], T[k, :3, 3]  # grasp frame = base frame here
        want = np.array([np.concatenate([R.T @ (pts[o] - t), R.T @ nrm[o], hp[k, p], hn[k, p]])
                         for o, p in expected.items()]).reshape(-1, 12)
        order = lambda a: a[np.lexsort(a[:, :3].T)]  # noqa: E731
        np.testing.assert_allclose(order(got), order(want), atol=1e-5)


def _jaws_across_a_box() -> tuple:
    """The parallel gripper's grasp across a 4 x 6 x 8 cm box (2 mm surface samples): hand,
    points, normals, the mapped grasp and its grasp frame."""
    hand = load_hand("parallel")
    pts, nrm = box_surface(np.array([0.04, 0.06, 0.08]), spacing_m=0.002)
    cgr = CGRs(np.array([[-0.02, 0.0, 0.06]]), np.array([[0.0, 0.0, -1.0]]),
               np.array([[1.0, 0.0, 0.0]]), np.array([0.04]), np.array([1.0]))
    m = map_grasps(cgr, hand, constraints=MapperConstraints(),
                   options=MapperOptions(depths_m=np.array([0.0]), check_collisions=False))
    frames = grasp_frames(hand, [m.grasp_type_names[m.grasp_type_index[0]]], np.array([0.04]))
    return hand, pts, nrm, m, frames


def test_closing_displacement_points_each_jaw_toward_the_other() -> None:
    """With a closing target the jaws move along the grasp frame's x (the closing direction)
    toward the object: contacts on the -x side move +x and the reverse, by the joints'
    travel, and the plain channels are the same as without it."""
    hand, pts, nrm, m, frames = _jaws_across_a_box()
    q_closing = m.q_full - 0.005  # each jaw 5 mm further in
    plain = extract_hoi(hand, m.T_world_base, m.q_full, frames, pts, nrm)
    hoi = extract_hoi(hand, m.T_world_base, m.q_full, frames, pts, nrm, q_closing=q_closing)
    assert plain.closing is None and np.array_equal(plain.features, hoi.features)
    c = hoi.features[0][hoi.mask[0]]
    move = hoi.closing[0][hoi.mask[0]]
    assert np.allclose(np.abs(move[:, 0]), 0.005, atol=1e-6)
    assert np.allclose(move[:, 1:], 0.0, atol=1e-6)
    assert (np.sign(move[:, 0]) == -np.sign(c[:, 6])).all()  # hand point x: its side
    assert not hoi.closing[0][~hoi.mask[0]].any()


def test_a_cut_to_fewer_contacts_is_the_first_of_the_full_set() -> None:
    """The HOI keeps contacts in a fixed random order of the object points, so extracting N
    contacts gives the first N of a larger extraction (what a model taking N is trained on)
    and the uncut count."""
    hand, pts, nrm, m, frames = _jaws_across_a_box()
    full = extract_hoi(hand, m.T_world_base, m.q_full, frames, pts, nrm, max_contacts=4096)
    cut = extract_hoi(hand, m.T_world_base, m.q_full, frames, pts, nrm, max_contacts=16)
    assert full.counts[0] > 32 and np.array_equal(cut.counts, full.counts)
    assert np.array_equal(cut.features, full.features[:, :16])
    assert cut.mask.all() and np.array_equal(cut.mask, full.mask[:, :16])


def test_query_threads_are_set_per_call_and_left_as_they_were() -> None:
    """``workers`` sets the nearest-neighbour threads of that call only: a request in another
    thread asking for one thread neither changes this thread's count nor the contacts."""
    from concurrent.futures import ThreadPoolExecutor

    from services.scorer import hoi as hoi_module

    hand, pts, nrm, m, frames = _jaws_across_a_box()
    controller = hoi_module._openmp()
    before = [lib["num_threads"] for lib in controller.info()]

    def run(workers: int) -> tuple[np.ndarray, list[int]]:
        seen: list[int] = []
        query = hoi_module.KDTree.query

        class Spy(hoi_module.KDTree):  # records the thread count each query runs with
            def query(self, *args, **kwargs):  # type: ignore[override]
                seen.extend(lib["num_threads"] for lib in controller.info())
                return query(self, *args, **kwargs)

        hoi_module.KDTree, real = Spy, hoi_module.KDTree
        try:
            hoi = extract_hoi(hand, m.T_world_base, m.q_full, frames, pts, nrm, workers=workers)
        finally:
            hoi_module.KDTree = real
        return hoi.features, seen

    with ThreadPoolExecutor(1) as pool:
        one, seen_one = pool.submit(run, 1).result()
    two, seen_two = run(2)
    assert seen_one and set(seen_one) == {1} and set(seen_two) == {2}
    assert np.array_equal(one, two)
    assert [lib["num_threads"] for lib in controller.info()] == before
