"""Temporal prior M_t (services.tracker.core): SE(3) helpers, the confidence, and tracking a
rendered validation scene whose target is moved, removed and put back (ground truth only
scores the answer)."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from services.perception.core import PerceptionOptions, perceive
from services.perception.features import Backbone, make_backbone
from services.perception.views import RgbdView
from services.tracker.core import (
    Frame,
    PoseEstimate,
    Tracker,
    TrackerOptions,
    TrackState,
    TrackTarget,
    TrackUpdate,
    confidence_of,
    extrapolate,
    move_grasps,
    se3,
    so3_exp,
)
from sim_harness.cameras import render
from sim_harness.geometry import point_mesh_distance
from sim_harness.scenes import SceneGenerator, load_scene_world
from sim_harness.world import World


def _hat(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


# --- so3_exp ---------------------------------------------------------------------------------
def test_so3_exp_of_zero_is_the_identity_with_a_finite_gradient() -> None:
    omega = torch.zeros(3, dtype=torch.float64, requires_grad=True)
    R = so3_exp(omega)
    np.testing.assert_array_equal(R.detach().numpy(), np.eye(3))
    R.sum().backward()
    assert omega.grad is not None and torch.isfinite(omega.grad).all()
    # The sum of a skew matrix is zero: d(sum R)/d omega = 0 at the identity.
    np.testing.assert_allclose(omega.grad.numpy(), 0.0, atol=1e-12)
    # And the Jacobian there is the first-order term: dR/d omega_i = hat(e_i), not NaN.
    J = torch.autograd.functional.jacobian(so3_exp, torch.zeros(3, dtype=torch.float64))
    assert torch.isfinite(J).all()
    for i in range(3):
        np.testing.assert_allclose(J[:, :, i].numpy(), _hat(np.eye(3)[i]), atol=1e-12)


def test_so3_exp_matches_scipy_and_is_orthonormal() -> None:
    rng = np.random.default_rng(0)
    vectors = np.concatenate([rng.normal(size=(20, 3)),  # up to ~3 rad
                              rng.normal(size=(5, 3)) * 1e-5,  # near the small-angle branch
                              [[np.pi - 1e-3, 0.0, 0.0], [0.0, 0.0, 2.5]]])
    for w in vectors:
        R = so3_exp(torch.from_numpy(w)).numpy()
        np.testing.assert_allclose(R, Rotation.from_rotvec(w).as_matrix(), atol=1e-9)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-9)
    # float32, as the optimiser uses it
    w = rng.normal(size=3).astype(np.float32)
    R = so3_exp(torch.from_numpy(w)).numpy()
    np.testing.assert_allclose(R, Rotation.from_rotvec(w).as_matrix(), atol=1e-5)


# --- extrapolate, move_grasps ----------------------------------------------------------------
def _step() -> np.ndarray:
    """One frame's motion: 1 cm along x, 0.4 cm along y and 5 deg of yaw about the object's
    own centroid (not the world origin), as a world-frame left factor."""
    c = np.array([0.12, 0.08, 0.05])
    R = Rotation.from_euler("z", 5, degrees=True).as_matrix()
    return se3(R, c + np.array([0.01, 0.004, 0.0]) - R @ c)


def test_extrapolate_one_frame_repeats_the_last_motion() -> None:
    T_prev = se3(Rotation.from_euler("xyz", [10, -20, 30], degrees=True).as_matrix(),
                 np.array([0.1, -0.05, 0.02]))
    D = _step()
    T_last = D @ T_prev
    np.testing.assert_allclose(extrapolate(T_prev, T_last, 1.0), D @ T_last, atol=1e-12)
    np.testing.assert_allclose(extrapolate(T_prev, T_last, 0.0), T_last, atol=1e-12)
    # Half a frame: half the angle (and a rigid transform).
    half = extrapolate(T_prev, T_last, 0.5) @ np.linalg.inv(T_last)
    angle = np.degrees(np.linalg.norm(Rotation.from_matrix(half[:3, :3]).as_rotvec()))
    assert angle == pytest.approx(2.5, abs=1e-9)


@pytest.mark.parametrize("D", [
    se3(np.eye(3), np.array([0.01, -0.02, 0.005])),  # pure translation
    se3(Rotation.from_euler("z", 5, degrees=True).as_matrix(), np.array([0.0, 0.0, 0.01])),
], ids=["translation", "screw-about-z"])
def test_extrapolate_two_frames_applies_the_motion_twice(D: np.ndarray) -> None:
    T_prev = se3(Rotation.from_euler("z", 30, degrees=True).as_matrix(),
                 np.array([0.1, 0.05, 0.0]))
    T_last = D @ T_prev
    np.testing.assert_allclose(extrapolate(T_prev, T_last, 2.0), D @ D @ T_last, atol=1e-12)


def test_extrapolate_two_frames_of_a_turn_about_the_object_applies_it_twice() -> None:
    D = _step()
    T_prev = np.eye(4)
    T_last = D @ T_prev
    np.testing.assert_allclose(extrapolate(T_prev, T_last, 2.0), D @ D @ T_last, atol=1e-4)


def test_move_grasps_left_multiplies_every_grasp() -> None:
    rng = np.random.default_rng(1)
    T = se3(Rotation.from_rotvec(rng.normal(size=3)).as_matrix(), rng.normal(size=3))
    grasps = np.stack([se3(Rotation.from_rotvec(rng.normal(size=3)).as_matrix(),
                           rng.normal(size=3)) for _ in range(7)])
    moved = move_grasps(T, grasps)
    assert moved.shape == (7, 4, 4)
    for g, m in zip(grasps, moved, strict=True):
        np.testing.assert_allclose(m, T @ g, atol=1e-12)
    np.testing.assert_allclose(move_grasps(np.eye(4), grasps), grasps)
    assert move_grasps(T, np.zeros((0, 4, 4))).shape == (0, 4, 4)


# --- confidence_of ---------------------------------------------------------------------------
def test_confidence_is_zero_without_visibility_or_inliers() -> None:
    assert confidence_of(1.0, 1.0, 0.0) == 0.0
    assert confidence_of(0.0, 1.0, 1.0) == 0.0
    assert confidence_of(0.0, 0.0, 0.0) == 0.0
    assert confidence_of(1.0, 0.95, 1.0) == pytest.approx(1.0)
    for args in [(1.0, 1.0, 1.0), (0.5, 0.7, 0.2), (2.0, 3.0, 5.0), (-1.0, -1.0, -1.0)]:
        assert 0.0 <= confidence_of(*args) <= 1.0


@pytest.mark.parametrize("similarity,visible", [(0.9, 1.0), (0.5, 1.0), (0.7, 0.15)])
def test_confidence_grows_with_the_inlier_fraction(similarity: float, visible: float) -> None:
    inliers = np.linspace(0.0, 1.0, 21)
    conf = np.array([confidence_of(f, similarity, visible) for f in inliers])
    assert conf[0] == 0.0
    assert (np.diff(conf) > 0).all(), conf


# --- the jump test of Tracker.update ---------------------------------------------------------
@pytest.mark.parametrize("centre", [
    (0.0, 0.0, 0.05),
    (0.3, 0.3, 0.05),  # 0.42 m from the origin: a 15 deg turn moves T's translation 11 cm
], ids=["at-origin", "workspace-corner"])
def test_a_confident_turn_in_place_is_not_a_jump(monkeypatch: pytest.MonkeyPatch,
                                                 centre: tuple[float, float, float]) -> None:
    c = np.array(centre)
    rng = np.random.default_rng(0)
    points = (c + rng.normal(scale=0.03, size=(200, 3))).astype(np.float32)
    tracker = Tracker(TrackTarget(points, np.ones((200, 8), np.float32)))
    R = Rotation.from_euler("z", 15, degrees=True).as_matrix()
    T = se3(R, c - R @ c)  # the centroid does not move
    # A perfect, fully confident estimate: only the tracker's own decision is tested.
    monkeypatch.setattr("services.tracker.core.estimate_pose",
                        lambda *a, **k: PoseEstimate(T, 1.0, 1.0, 1.0, 1.0, 200, 30))
    update = tracker.update(Frame(None, np.zeros((0, 3), np.float32), None), 0.2)
    assert update.state is TrackState.TRACKING
    np.testing.assert_allclose(update.T_0_t, T)


def test_a_doubtful_estimate_gets_the_wide_search_too(monkeypatch: pytest.MonkeyPatch) -> None:
    points = np.random.default_rng(0).normal(scale=0.03, size=(200, 3)).astype(np.float32)
    tracker = Tracker(TrackTarget(points, np.ones((200, 8), np.float32)))
    calls: list[float] = []
    shoved = se3(np.eye(3), np.array([0.04, 0.0, 0.0]))

    def fake(target, frame, T_init, T_prior, options, iterations=None, scoring_points_m=None):
        calls.append(options.crop_margin_m)
        wide = options.crop_margin_m > TrackerOptions().crop_margin_m
        # the narrow search finds a poor fit; the wide one the shoved object
        return PoseEstimate(shoved if wide else np.eye(4), 0.9 if wide else 0.5, 1.0, 1.0,
                            1.0, 200, 30)

    monkeypatch.setattr("services.tracker.core.estimate_pose", fake)
    frame = Frame(None, np.zeros((0, 3), np.float32), None)
    for k in range(1, 4):
        update = tracker.update(frame, 0.2 * k)
        assert update.state is TrackState.TRACKING and update.confidence == 0.9
    assert len(calls) == 6  # narrow then wide, every frame, because the narrow one doubts
    np.testing.assert_allclose(update.T_0_t, shoved)


# --- tracking a rendered scene ---------------------------------------------------------------
@dataclass
class TrackScene:
    world: World
    cameras: list
    backbone: Backbone
    body: int  # the target's PyBullet body
    points_m: np.ndarray  # its perceived points at t = 0
    descriptors: np.ndarray
    T0: np.ndarray  # ground-truth object pose at t = 0

    def views(self) -> list[RgbdView]:
        out = []
        for cam in self.cameras:
            f = render(self.world.client_id, cam)
            out.append(RgbdView(f.rgb, np.where(f.depth_m > 0, f.depth_m, np.nan)
                                .astype(np.float32), f.camera.intrinsics.K,
                                f.camera.T_world_camera))
        return out

    def move(self, dxyz: tuple[float, float, float], yaw_deg: float) -> np.ndarray:
        """Put the target at its t = 0 pose shifted by dxyz and turned by yaw about world z;
        returns the true T_0_t = T_obj(t) T_obj(0)^-1."""
        R = Rotation.from_euler("z", yaw_deg, degrees=True) * Rotation.from_matrix(self.T0[:3, :3])
        self.world.set_pose(self.body, self.T0[:3, 3] + np.asarray(dxyz), R.as_quat())
        return self.world.T_world_object(self.body) @ np.linalg.inv(self.T0)


@pytest.fixture(scope="module")
def track_scene() -> Iterator[TrackScene]:
    scene = SceneGenerator("validation").generate("loose", 1)  # two objects
    world = load_scene_world(scene)
    try:
        backbone = make_backbone()
        ts = TrackScene(world, list(scene.cameras), backbone, -1, np.zeros((0, 3)),
                        np.zeros((0, 0)), np.eye(4))
        perceived = perceive(ts.views(), backbone, PerceptionOptions())
        target = max(perceived.instances, key=lambda i: i.point_count)
        mask = perceived.instance_ids == target.instance_id
        points = perceived.cloud.points_m[mask].astype(np.float32)
        # The body the target's points lie on (ground truth, for scoring only).
        dist = np.stack([point_mesh_distance(points, world.object_mesh_world(b)[0])
                         for b in world.object_ids])
        owners = np.asarray(world.object_ids)[dist.argmin(axis=0)]
        body = int(np.bincount(owners).argmax())
        assert (owners == body).mean() > 0.95, "the target instance mixes two objects"
        ts.body, ts.points_m = body, points
        ts.descriptors = perceived.descriptors[mask].astype(np.float32)
        ts.T0 = world.T_world_object(body)
        yield ts
    finally:
        world.close()


def _errors(track_scene: TrackScene, T_est: np.ndarray, T_true: np.ndarray,
            ) -> tuple[float, float]:
    """Mean displacement error (m) over the target's points, and the rotation error (deg)."""
    p = track_scene.points_m.astype(np.float64)
    est = p @ T_est[:3, :3].T + T_est[:3, 3]
    true = p @ T_true[:3, :3].T + T_true[:3, 3]
    dR = Rotation.from_matrix(T_est[:3, :3].T @ T_true[:3, :3])
    return (float(np.linalg.norm(est - true, axis=1).mean()),
            float(np.degrees(np.linalg.norm(dR.as_rotvec()))))


def test_tracks_a_moving_object_loses_it_out_of_view_and_reacquires_it(
        track_scene: TrackScene) -> None:
    opts = TrackerOptions()
    tracker = Tracker(TrackTarget(track_scene.points_m, track_scene.descriptors), opts)
    assert tracker.state is TrackState.INITIALIZED
    stamp = 0.0

    def frame() -> TrackUpdate:
        nonlocal stamp
        stamp += 0.2
        return tracker.update(tracker.observe(track_scene.views(), track_scene.backbone),
                              stamp)

    # ~1 cm and 5 deg of yaw per frame.
    for k in range(1, 4):
        T_true = track_scene.move((0.01 * k, 0.003 * k, 0.0), 5.0 * k)
        update = frame()
        e_t, e_r = _errors(track_scene, update.T_0_t, T_true)
        assert update.state is TrackState.TRACKING, (k, update.confidence)
        assert update.confidence >= opts.lost_confidence
        assert e_t < 0.01 and e_r < 5.0, (k, e_t, e_r)
        np.testing.assert_allclose(update.T_0_t, tracker.T_0_t)
    last_good = update.T_0_t

    # Out of view (far outside the workspace): lost, the last trusted pose kept.
    R0 = Rotation.from_matrix(track_scene.T0[:3, :3]).as_quat()
    track_scene.world.set_pose(track_scene.body, [5.0, 0.0, track_scene.T0[2, 3]], R0)
    update = frame()
    assert update.state is TrackState.LOST
    assert update.confidence < opts.lost_confidence
    np.testing.assert_allclose(update.T_0_t, last_good)

    # Back near where it was last seen (2 cm on, 5 deg more): reacquired, then tracked.
    T_true = track_scene.move((0.05, 0.009, 0.0), 20.0)
    update = frame()
    assert update.state is TrackState.REACQUIRED, update.confidence
    assert update.confidence >= opts.reacquire_confidence
    e_t, e_r = _errors(track_scene, update.T_0_t, T_true)
    assert e_t < 0.01 and e_r < 5.0, (e_t, e_r)
    T_true = track_scene.move((0.06, 0.012, 0.0), 25.0)
    update = frame()
    assert update.state is TrackState.TRACKING
    e_t, e_r = _errors(track_scene, update.T_0_t, T_true)
    assert e_t < 0.01 and e_r < 5.0, (e_t, e_r)
