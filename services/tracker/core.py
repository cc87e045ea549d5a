"""Temporal prior M_t: the target's rigid motion T_0->t over RGB-D frames, and its grasps moved
with it (paper eqs. prior_d3field_optimization_objective, prior_dynamic_grasp_update).

Per frame the pose is found by Adam on an SE(3) parameterisation (axis-angle about the
target's centroid + translation), warm-started from a constant-velocity prediction, minimising

    w_f * mean_visible ||F(R p + t | W_t) - r_0||^2       (D3Fields feature consistency)
  + w_g * mean_q rho(min_n ||q - (R p_n + t)||)           (geometry: observed points near the
                                                           prediction lie on the moved model)
  + w_r * (||omega - omega_pred||^2 + ||t - t_pred||^2 / s^2)   (distance regularisation)

where rho is Geman-McClure with a scale annealed from coarse to fine. The tracked points are
projected into the frame as the propagated mask (the observed points near the prediction), so
a neighbour never takes the target over. A low confidence flags the track ``lost``; each later
frame then searches every object cluster for the target and ``reacquired`` ends the loss.

Pure numpy/torch: no gRPC. ``Tracker`` is one session's state.
"""

from __future__ import annotations

import enum
import time
from dataclasses import dataclass, field, replace

import numpy as np
import torch
from scipy.linalg import expm, logm
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from services.perception.features import Backbone, ViewStack, feature_field, view_features
from services.perception.fusion import DEFAULT_WORKSPACE_M, backproject, voxel_downsample
from services.perception.instances import Plane, euclidean_clusters, fit_table_plane
from services.perception.views import RgbdView


class TrackState(enum.Enum):
    INITIALIZED = "initialized"
    TRACKING = "tracking"
    LOST = "lost"
    REACQUIRED = "reacquired"


@dataclass
class TrackerOptions:
    # Adam steps per frame. The paper takes 100 from a cold start; warm-started from the
    # constant-velocity guess, 40 came within 0.3 mm / 0.1 deg of 100 on a validation scene
    # at a tenth of the time, and 30 keep a frame near 200 ms on two cores.
    iterations: int = 30
    reacquire_iterations: int = 40  # per candidate cluster and turn while lost
    lr_rotation_rad: float = 0.01
    lr_translation_m: float = 0.002
    max_model_points: int = 256  # optimised
    max_scoring_points: int = 4096  # dense copy for the inlier test of the confidence
    max_observed_points: int = 512
    w_feature: float = 1.0
    w_geometry: float = 4.0
    w_prior: float = 0.05
    prior_scale_m: float = 0.02
    # Geman-McClure scale, annealed linearly from coarse to fine over the iterations.
    sigma_coarse_m: float = 0.02
    sigma_fine_m: float = 0.004
    inlier_m: float = 0.006
    # The confidence's inlier fraction counts the observed points this close to the estimate.
    score_margin_m: float = 0.02
    # Nearest model point of each observed point, found without gradient every this many
    # steps (a differentiable cdist-min was half of a step's time; every 3 steps cost 1.4
    # deg of rotation error on validation scenes for 15 % less time).
    reassociate_every: int = 1
    # Observed points farther than this from the predicted model are not the target's.
    crop_margin_m: float = 0.03
    # Below: lost. Set before any benchmark (a tracked object scores 0.6-1.0, one out of
    # view 0); docs/results/tracking.md reports the states the validation clips reached.
    lost_confidence: float = 0.35
    reacquire_confidence: float = 0.5
    # Below: the wide search runs too. On validation shoves it cut lost frames 16 -> 3 of
    # 144; conveyor frames fall below it 6 times in 144.
    doubt_confidence: float = 0.8
    # Pose change between two frames, above which the estimate is refused as a jump.
    max_step_translation_m: float = 0.10
    voxel_size_m: float = 0.004
    workspace: tuple[np.ndarray, np.ndarray] = DEFAULT_WORKSPACE_M


@dataclass
class TrackTarget:
    """The target at t = 0, world frame: points, unit descriptors r_0 (F(p | W_0))."""

    points_m: np.ndarray  # float32 [N, 3]
    descriptors: np.ndarray  # float32 [N, D]

    def __post_init__(self) -> None:
        if self.points_m.ndim != 2 or self.points_m.shape[1] != 3 or len(self.points_m) < 10:
            raise ValueError(f"target points must be [N>=10, 3], got {self.points_m.shape}")
        if len(self.descriptors) != len(self.points_m):
            raise ValueError(f"{len(self.descriptors)} descriptors for "
                             f"{len(self.points_m)} target points")

    @property
    def centroid_m(self) -> np.ndarray:
        return self.points_m.mean(axis=0)

    def subsample(self, n: int, seed: int = 0) -> TrackTarget:
        if len(self.points_m) <= n:
            return self
        idx = np.sort(np.random.default_rng(seed).choice(len(self.points_m), n, replace=False))
        return TrackTarget(self.points_m[idx], self.descriptors[idx])


@dataclass
class Frame:
    """One observation W_t: the feature field's inputs and the observed points off the table."""

    views: ViewStack
    object_points_m: np.ndarray  # float32 [M, 3]
    table: Plane | None
    stage_ms: dict[str, float] = field(default_factory=dict)


def _backproject_strided(view: RgbdView, stride: int) -> np.ndarray:
    """World points of every ``stride``-th pixel in both directions (K rescaled to match)."""
    if stride <= 1:
        return backproject(view.depth_m, view.K, view.T_world_camera)[0]
    K = view.K.copy()
    K[:2] /= stride  # pixel (u, v) of the strided image is (s u, s v): u = fx X / Z + cx
    return backproject(np.ascontiguousarray(view.depth_m[::stride, ::stride]), K,
                       view.T_world_camera)[0]


def observed_points(views: list[RgbdView], table: Plane | None, voxel_m: float,
                    workspace: tuple[np.ndarray, np.ndarray], clearance_m: float = 0.006,
                    pixel_stride: int = 2) -> tuple[np.ndarray, Plane | None]:
    """Back-projected, cropped, voxelised points above the table (the table plane is fitted
    when not given). Every second pixel: at the rig's ~2 mm pixel footprint that is still
    denser than the voxel. No normals or outlier pass: the robust geometric term does not
    need them, and a frame has ~200 ms."""
    pts = np.concatenate([_backproject_strided(v, pixel_stride) for v in views])
    lo, hi = workspace
    pts = pts[np.all((pts >= lo) & (pts <= hi), axis=1)]
    if len(pts) == 0:
        return pts.astype(np.float32), table
    (pts,) = voxel_downsample(pts, voxel_m)
    plane = table if table is not None else fit_table_plane(pts)
    if plane is not None:
        pts = pts[plane.height(pts) > clearance_m]
    return pts.astype(np.float32), plane


def prepare_frame(views: list[RgbdView], backbone: Backbone,
                  options: TrackerOptions | None = None, table: Plane | None = None) -> Frame:
    """Backbone features and the observed object points of one frame's views."""
    opts = options or TrackerOptions()
    t0 = time.perf_counter()
    points, plane = observed_points(views, table, opts.voxel_size_m, opts.workspace)
    t1 = time.perf_counter()
    feats = view_features(backbone, [v.rgb for v in views])
    stack = ViewStack.from_views(feats, [v.depth_m for v in views], [v.K for v in views],
                                 [v.T_world_camera for v in views])
    t2 = time.perf_counter()
    return Frame(stack, points, plane,
                 {"fusion": (t1 - t0) * 1000, "features": (t2 - t1) * 1000})


def describe(target_points_m: np.ndarray, frame: Frame) -> np.ndarray:
    """r_0 = F(p | W_0) for a target given only by its points (unit rows; zero where unseen)."""
    with torch.no_grad():
        f, _ = feature_field(torch.from_numpy(np.asarray(target_points_m, np.float32)),
                             frame.views)
    return torch.nn.functional.normalize(f, dim=1).numpy().astype(np.float32)


# --- SE(3) -----------------------------------------------------------------------------------
def so3_exp(omega: torch.Tensor) -> torch.Tensor:
    """Rodrigues: [3] axis-angle -> [3, 3], smooth at zero (first-order near it)."""
    theta2 = (omega * omega).sum()
    small = theta2 <= 1e-8
    # The unused branch of torch.where still gets a gradient: keep it finite (0/0 is NaN).
    safe2 = torch.where(small, torch.ones_like(theta2), theta2)
    theta = torch.sqrt(safe2)
    K = torch.zeros(3, 3, dtype=omega.dtype)
    K = K.index_put((torch.tensor([0, 0, 1, 1, 2, 2]), torch.tensor([1, 2, 0, 2, 0, 1])),
                    torch.stack([-omega[2], omega[1], omega[2], -omega[0], -omega[1], omega[0]]))
    a = torch.where(small, 1 - theta2 / 6, torch.sin(theta) / theta)
    b = torch.where(small, 0.5 - theta2 / 24, (1 - torch.cos(theta)) / safe2)
    return torch.eye(3, dtype=omega.dtype) + a * K + b * (K @ K)


def se3(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def extrapolate(T_prev: np.ndarray, T_last: np.ndarray, ratio: float) -> np.ndarray:
    """Constant velocity: the motion D = T_last T_prev^-1 applied ``ratio`` more times to
    T_last, D^ratio T_last, with D^ratio = exp(ratio log D) on SE(3) (a screw, so the
    result does not depend on where the world origin is)."""
    delta = T_last @ np.linalg.inv(T_prev)
    step = np.real(expm(ratio * np.real(logm(delta))))
    step[3] = (0.0, 0.0, 0.0, 1.0)
    return step @ T_last


def move_grasps(T_0_t: np.ndarray, T_world_grasp_0: np.ndarray) -> np.ndarray:
    """g_t = T_0->t g_0 (eq. prior_dynamic_grasp_update): [4, 4] x [G, 4, 4] -> [G, 4, 4]."""
    return np.einsum("ij,gjk->gik", T_0_t, T_world_grasp_0)


# --- pose estimation -------------------------------------------------------------------------
@dataclass
class PoseEstimate:
    T_0_t: np.ndarray  # [4, 4], world frame
    confidence: float
    inlier_fraction: float  # observed crop points within inlier_m of the moved model
    feature_similarity: float  # mean cosine of F(p_t) and r_0 over visible model points
    visible_fraction: float  # model points some view sees at the estimated pose
    observed_points: int  # points in the propagated mask
    iterations: int


def crop_observed(points_m: np.ndarray, model_world_m: np.ndarray, margin_m: float,
                  max_points: int, seed: int = 0) -> np.ndarray:
    """The propagated mask: observed points within ``margin_m`` of the predicted model."""
    if len(points_m) == 0:
        return points_m
    d, _ = cKDTree(model_world_m).query(points_m, distance_upper_bound=margin_m)
    near = points_m[np.isfinite(d)]
    if len(near) > max_points:
        near = near[np.random.default_rng(seed).choice(len(near), max_points, replace=False)]
    return near


def confidence_of(inlier_fraction: float, feature_similarity: float,
                  visible_fraction: float) -> float:
    """Geometry and appearance must both agree; an unseen target has no confidence.

    The feature similarity of an exact pose is ~0.9 on the embedded backbone (views change
    as the object moves), and of a wrong one ~0.5: mapped linearly to [0, 1] over 0.5-0.9."""
    appearance = float(np.clip((feature_similarity - 0.5) / 0.4, 0.0, 1.0))
    seen = float(np.clip(visible_fraction / 0.3, 0.0, 1.0))
    return float(np.clip(inlier_fraction, 0.0, 1.0) * (0.5 + 0.5 * appearance) * seen)


def estimate_pose(target: TrackTarget, frame: Frame, T_init: np.ndarray,
                  T_prior: np.ndarray | None = None, options: TrackerOptions | None = None,
                  iterations: int | None = None, scoring_points_m: np.ndarray | None = None,
                  ) -> PoseEstimate:
    """argmin over (R, t) of the feature, geometry and prior terms, from ``T_init``.

    ``scoring_points_m``: a denser sample of the target at t = 0 for the inlier test (a
    sparse model leaves observed points of its own surface farther than ``inlier_m``)."""
    opts = options or TrackerOptions()
    n_iter = opts.iterations if iterations is None else iterations
    P0 = torch.from_numpy(np.asarray(target.points_m, np.float32))
    r0 = torch.nn.functional.normalize(torch.from_numpy(target.descriptors), dim=1)
    has_r0 = (r0.abs().sum(dim=1) > 0).float()
    c0 = P0.mean(dim=0)
    T_init_t = torch.from_numpy(T_init).float()
    R_init = T_init_t[:3, :3]
    # Parameterised about the centroid: p_t = R (p - c0) + c0 + t; rotations then barely
    # move the centre, so rotation and translation steps are decoupled.
    t_init = T_init_t[:3, 3] + R_init @ c0 - c0
    model_pred = (P0 @ R_init.T + T_init_t[:3, 3]).numpy()
    observed = torch.from_numpy(crop_observed(frame.object_points_m, model_pred,
                                              opts.crop_margin_m, opts.max_observed_points))
    prior = torch.from_numpy(T_prior if T_prior is not None else T_init).float()
    prior_rot = torch.from_numpy(Rotation.from_matrix(
        (prior[:3, :3] @ R_init.T).numpy().astype(np.float64)).as_rotvec()).float()
    prior_t = prior[:3, 3] + prior[:3, :3] @ c0 - c0

    omega = torch.zeros(3, requires_grad=True)
    trans = torch.zeros(3, requires_grad=True)
    # Adam's step is ~lr per coordinate: one learning rate per unit (rad, m) via scaling.
    adam = torch.optim.Adam([omega, trans], lr=1.0)
    lr_scale = torch.tensor([opts.lr_rotation_rad, opts.lr_translation_m])

    def pose(om: torch.Tensor, tr: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        R = so3_exp(om * lr_scale[0]) @ R_init
        return R, t_init + tr * lr_scale[1]

    def moved(R: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        return (P0 - c0) @ R.T + c0 + t

    for k in range(n_iter):
        frac = k / max(n_iter - 1, 1)
        sigma = opts.sigma_coarse_m + (opts.sigma_fine_m - opts.sigma_coarse_m) * frac
        R, t = pose(omega, trans)
        P = moved(R, t)
        f, w = feature_field(P, frame.views)
        vis = (w > 0).float() * has_r0
        loss_f = ((f - r0) ** 2).sum(dim=1).mul(vis).sum() / vis.sum().clamp(min=1.0)
        loss = opts.w_feature * loss_f
        if len(observed):
            if k % opts.reassociate_every == 0:  # ICP-style: nearest model points held fixed
                with torch.no_grad():
                    nearest = torch.cdist(observed, P).argmin(dim=1)
            d2 = ((observed - P[nearest]) ** 2).sum(dim=1)
            loss = loss + opts.w_geometry * (d2 / (d2 + sigma ** 2)).mean()
        om_world = omega * lr_scale[0]
        loss = loss + opts.w_prior * (((om_world - prior_rot) ** 2).sum()
                                      + ((t - prior_t) ** 2).sum() / opts.prior_scale_m ** 2)
        adam.zero_grad()
        loss.backward()
        adam.step()
        for g in adam.param_groups:  # cosine decay: large steps first, a settled pose last
            g["lr"] = 0.5 * (1 + np.cos(np.pi * (k + 1) / n_iter))

    with torch.no_grad():
        R, t = pose(omega, trans)
        P = moved(R, t)
        f, w = feature_field(P, frame.views)
        vis = (w > 0) & (has_r0 > 0)
        sim = float((torch.nn.functional.normalize(f[vis], dim=1) * r0[vis]).sum(dim=1).mean()
                    ) if vis.any() else 0.0
        visible = float(vis.float().mean())
        T = se3(R.numpy().astype(np.float64),
                (c0 + t - R @ c0).numpy().astype(np.float64))
        # Inliers among the observed points near the estimate (not the search crop, which a
        # wide search fills with neighbours): the propagated mask at the final pose.
        dense = target.points_m if scoring_points_m is None else scoring_points_m
        moved_dense = np.asarray(dense, np.float64) @ T[:3, :3].T + T[:3, 3]
        near = crop_observed(frame.object_points_m, moved_dense, opts.score_margin_m,
                             4 * opts.max_observed_points)
        if len(near):
            dist, _ = cKDTree(moved_dense).query(near.astype(np.float64))
            inliers = float((dist < opts.inlier_m).mean())
        else:
            inliers = 0.0
    return PoseEstimate(T, confidence_of(inliers, sim, visible), inliers, sim, visible,
                        len(observed), n_iter)


# --- a session ---------------------------------------------------------------------------------
@dataclass
class TrackUpdate:
    state: TrackState
    T_0_t: np.ndarray
    confidence: float
    estimate: PoseEstimate | None
    stage_ms: dict[str, float]


class Tracker:
    """One target over a stream of frames. Not thread-safe: one session, one caller."""

    def __init__(self, target: TrackTarget, options: TrackerOptions | None = None) -> None:
        self.options = options or TrackerOptions()
        self.target = target.subsample(self.options.max_model_points)
        self.scoring_points_m = target.subsample(self.options.max_scoring_points).points_m
        self.table: Plane | None = None  # fitted on the first frame, kept for the session
        self.state = TrackState.INITIALIZED
        self.T_0_t = np.eye(4)
        self._history: list[tuple[float, np.ndarray]] = []  # (stamp_s, pose) of good frames

    def _predict(self, stamp_s: float) -> np.ndarray:
        if len(self._history) < 2:
            return self._history[-1][1] if self._history else np.eye(4)
        (s0, T0), (s1, T1) = self._history[-2], self._history[-1]
        dt = s1 - s0
        ratio = (stamp_s - s1) / dt if dt > 1e-6 else 1.0
        return extrapolate(T0, T1, float(np.clip(ratio, 0.0, 5.0)))

    @classmethod
    def from_reference(cls, points_m: np.ndarray, views: list[RgbdView], backbone: Backbone,
                       options: TrackerOptions | None = None) -> Tracker:
        """A tracker whose r_0 is sampled at ``points_m`` in the views of t = 0 (and whose
        table is theirs)."""
        opts = options or TrackerOptions()
        ref = prepare_frame(views, backbone, opts)
        tracker = cls(TrackTarget(points_m, describe(points_m, ref)), opts)
        tracker.table = ref.table
        return tracker

    def observe(self, views: list[RgbdView], backbone: Backbone) -> Frame:
        """``prepare_frame`` with the session's table (fitted once, on the first frame)."""
        frame = prepare_frame(views, backbone, self.options, self.table)
        self.table = frame.table
        return frame

    def update(self, frame: Frame, stamp_s: float) -> TrackUpdate:
        t0 = time.perf_counter()
        opts = self.options
        if self.state is not TrackState.LOST:
            T_pred = self._predict(stamp_s)
            est = estimate_pose(self.target, frame, T_pred, T_pred, opts,
                                scoring_points_m=self.scoring_points_m)
            if len(self._history) < 2 or est.confidence < opts.doubt_confidence:
                # No velocity yet (the first update, or after a reacquisition), or a doubtful
                # estimate (a shove the velocity did not predict): also search a doubled crop
                # for twice as long and keep the more confident estimate (the wide search
                # alone lets neighbours pull a target in clutter; the narrow one alone loses
                # fast objects).
                wide = estimate_pose(self.target, frame, T_pred, T_pred, replace(
                    opts, crop_margin_m=2 * opts.crop_margin_m, iterations=2 * opts.iterations),
                    scoring_points_m=self.scoring_points_m)
                est = max(est, wide, key=lambda e: e.confidence)
            # Measured at the target: a turn in place moves T's translation by 2 sin(θ/2)|c|.
            c0 = self.target.centroid_m
            step = (est.T_0_t[:3, :3] - T_pred[:3, :3]) @ c0 + est.T_0_t[:3, 3] - T_pred[:3, 3]
            jump = np.linalg.norm(step) > opts.max_step_translation_m
            if est.confidence >= opts.lost_confidence and not jump:
                self._accept(est, stamp_s, TrackState.TRACKING)
            else:
                self.state = TrackState.LOST
                self._history.clear()
        else:
            est = self._reacquire(frame)
            if est is not None and est.confidence >= opts.reacquire_confidence:
                self._accept(est, stamp_s, TrackState.REACQUIRED)
        stage = dict(frame.stage_ms)
        stage["pose"] = (time.perf_counter() - t0) * 1000
        conf = est.confidence if est is not None else 0.0
        return TrackUpdate(self.state, self.T_0_t.copy(), conf, est, stage)

    def _accept(self, est: PoseEstimate, stamp_s: float, state: TrackState) -> None:
        self.T_0_t = est.T_0_t
        self.state = state
        self._history = [*self._history[-1:], (stamp_s, est.T_0_t)]

    def _reacquire(self, frame: Frame) -> PoseEstimate | None:
        """Search every object cluster: the target's last orientation and four turns about
        the vertical, centred on the cluster; the most confident estimate wins."""
        pts = frame.object_points_m
        if len(pts) < 30:
            return None
        ids = euclidean_clusters(pts.astype(np.float64), 0.01, 30)
        c0 = self.target.centroid_m
        best: PoseEstimate | None = None
        R_last = self.T_0_t[:3, :3]
        for cid in np.unique(ids[ids > 0]).tolist():
            centre = pts[ids == cid].mean(axis=0)
            for yaw in (0.0, 0.5 * np.pi, np.pi, 1.5 * np.pi):
                R = Rotation.from_euler("z", yaw).as_matrix() @ R_last
                T = se3(R, centre - R @ c0)
                est = estimate_pose(self.target, frame, T, T, self.options,
                                    self.options.reacquire_iterations, self.scoring_points_m)
                if best is None or est.confidence > best.confidence:
                    best = est
        return best
