"""Grasp tracking (paper Table 4) in PyBullet, through the public API (gRPC ``TrackGrasp``).

A clip is a cluttered scene whose objects move together rigidly on the table (a conveyor
that also turns; the same relative motion as the paper's moving camera) for ``FRAMES``
frames at ``FRAME_DT_S``. Up to three objects are tracked at once, each in its own
``TrackGrasp`` session: the robot plans on the first frame (mode cluttered, the object chosen
by a pixel of it, as a user would click it) and keeps its top-10 grasps; every later frame
goes to every session and each update's grasps are compared with the ground truth
``g_t = T_obj(t) T_obj(0)^-1 g_0`` (MGTA, e_trans, e_rot: `sim_harness.tracking_metrics`).

Ground truth (object poses, the segmentation used to pick the pixel) only chooses targets
and scores. The static baseline keeps g_0 (what a robot without the temporal prior does).
"""

from __future__ import annotations

import contextlib
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from adavlg.client import AdavlgError, GraspClient, TrackStream
from adavlg.codecs import matrix_to_quat_xyzw
from sim_harness.cameras import render
from sim_harness.loop import append_record, stack_down, target_body, views_from_frames
from sim_harness.scenes import GeneratorSettings, SceneGenerator, load_scene_world
from sim_harness.tracking_metrics import (
    FrameGrasps,
    clear_counts,
    ground_truth_grasps,
    identity_errors,
)
from sim_harness.world import World

FRAMES = 7  # the paper's clip length: the plan's frame and six updates
FRAME_DT_S = 0.2  # 5 Hz, the paper's real-robot update rate
TOP_GRASPS = 10  # per tracked object, as the paper's baselines
MAX_TRACKED = 3
# Kinds whose shape turns into itself about the vertical (a can, a bowl): a turn about that
# axis cannot be seen, and the paper names them its tracker's failure case. Reported apart.
ROTATIONALLY_SYMMETRIC = frozenset({"can", "bowl", "bottle", "cup", "ball"})
LEVEL = "random"
# (speed range m/s, turn rate range deg/s, objects tracked at once): the paper's conveyor,
# a harder one, and the conveyor with one target (the update rate a robot tracking one
# object gets: 2-3 sessions share the two cores).
PROFILES: dict[str, tuple[tuple[float, float], tuple[float, float], int]] = {
    "conveyor": ((0.02, 0.05), (5.0, 15.0), MAX_TRACKED),
    "fast": ((0.10, 0.20), (20.0, 45.0), MAX_TRACKED),
    "single": ((0.02, 0.05), (5.0, 15.0), 1),
}


@dataclass
class ClipRecord:
    split: str
    scene_seed: int
    profile: str
    hand: str
    speed_m_s: float
    turn_deg_s: float
    tracked: int  # sessions that had grasps to track
    mgta: float
    mgta_static: float
    e_trans_cm: float
    e_rot_deg: float
    e_trans_static_cm: float
    e_rot_static_deg: float
    states: dict[str, int] = field(default_factory=dict)
    frame_ms: list[float] = field(default_factory=list)  # tracker time per processed frame
    latency_ms: list[float] = field(default_factory=list)  # send -> update, per session frame
    objects: list[str] = field(default_factory=list)
    # per tracked object: kind, e_trans_cm, e_rot_deg (identity errors of its grasps)
    per_object: list[dict[str, Any]] = field(default_factory=list)
    note: str = ""


def scene_motion(t_s: float, centre_m: np.ndarray, velocity_m_s: np.ndarray,
                 turn_rad_s: float) -> np.ndarray:
    """M(t): turn about the vertical through ``centre_m`` and translate, world frame."""
    c, s = np.cos(turn_rad_s * t_s), np.sin(turn_rad_s * t_s)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    M = np.eye(4)
    M[:3, :3] = R
    M[:3, 3] = centre_m - R @ centre_m + velocity_m_s * t_s
    return M


def pick_pixel(frames: list[Any], body: int) -> tuple[int, int, int] | None:
    """(view, u, v) of the body where a user would click it: in the view that sees most of
    it, the mask pixel deepest inside the mask (edges may fall off the fused cloud)."""
    from scipy.ndimage import distance_transform_edt

    counts = [int((f.body_id == body).sum()) for f in frames]
    view = int(np.argmax(counts))
    if counts[view] < 30:
        return None
    inside = distance_transform_edt(frames[view].body_id == body)
    v, u = np.unravel_index(int(np.argmax(inside)), inside.shape)
    return view, int(u), int(v)


def place_objects(world: World, T_world_objects: dict[int, np.ndarray],
                  M: np.ndarray | None = None) -> None:
    """Teleport every object ``b`` to ``M @ T_world_objects[b]`` (to its pose when no M)."""
    for b, T_b in T_world_objects.items():
        T = T_b if M is None else M @ T_b
        world.set_pose(b, T[:3, 3], matrix_to_quat_xyzw(T[:3, :3]))


def run_clip(client: GraspClient, hand: str, split: str, seed: int, profile: str,
             generator: SceneGenerator) -> ClipRecord:
    rng = np.random.default_rng([seed, 4242])
    (v_lo, v_hi), (w_lo, w_hi), max_tracked = PROFILES[profile]
    speed = float(rng.uniform(v_lo, v_hi))
    heading = float(rng.uniform(0, 2 * np.pi))
    turn_deg = float(rng.uniform(w_lo, w_hi) * rng.choice([-1.0, 1.0]))
    velocity = speed * np.array([np.cos(heading), np.sin(heading), 0.0])
    scene = generator.generate(LEVEL, seed)
    world = load_scene_world(scene)
    streams: list[tuple[TrackStream, int, np.ndarray, np.ndarray]] = []
    try:
        bodies = list(world.object_ids)
        frames = [render(world.client_id, c) for c in scene.cameras]
        views = views_from_frames(frames)
        T0 = {b: world.T_world_object(b) for b in bodies}
        order = rng.permutation(len(bodies))
        objects: list[str] = []
        for i in order:
            if len(streams) >= max_tracked:
                break
            body = bodies[int(i)]
            pixel = pick_pixel(frames, body)
            if pixel is None:
                continue
            try:
                stream = client.track(views, hand, target_pixel=pixel,
                                      max_candidates=TOP_GRASPS)
            except AdavlgError as exc:
                if exc.status != "INVALID_ARGUMENT":  # a pixel perception did not keep
                    raise
                continue
            if not stream.tracking:
                stream.close()
                continue
            plan = stream.plan
            inst = plan.grasps[0].source.instance_id
            keep = np.array([g.source.instance_id == inst for g in plan.grasps])
            c = plan.grasps[0].source.contact_point_m
            gt_body = target_body(world, np.array([c.x, c.y, c.z]))
            streams.append((stream, gt_body, plan.T_world_base[keep], np.flatnonzero(keep)))
            objects.append(world.objects[gt_body].spec.kind)
        rec = ClipRecord(split, seed, profile, hand, speed, turn_deg, len(streams), 0.0, 0.0,
                         float("nan"), float("nan"), float("nan"), float("nan"),
                         objects=objects)
        if not streams:
            rec.note = "no object had grasps to track"
            return rec
        centre = np.mean([T0[b][:3, 3] for b in bodies], axis=0)
        centre[2] = 0.0
        preds: list[list[FrameGrasps]] = [[] for _ in streams]
        static: list[list[FrameGrasps]] = [[] for _ in streams]
        truth: list[list[FrameGrasps]] = [[] for _ in streams]
        for k in range(1, FRAMES):
            place_objects(world, T0, scene_motion(k * FRAME_DT_S, centre, velocity,
                                                  np.radians(turn_deg)))
            views = views_from_frames([render(world.client_id, c) for c in scene.cameras])
            sent = []
            for stream, *_ in streams:
                stream.send(views, stamp_s=k * FRAME_DT_S)
                sent.append(time.perf_counter())
            for j, (stream, gt_body, G0, ids) in enumerate(streams):
                update = stream.recv()
                if update is None:
                    raise AdavlgError("INTERNAL", "track stream ended early", stream.request_id)
                rec.latency_ms.append((time.perf_counter() - sent[j]) * 1000)
                rec.frame_ms.append(update.stage_ms.get("frame", 0.0))
                rec.states[update.state] = rec.states.get(update.state, 0) + 1
                gt = ground_truth_grasps(T0[gt_body], world.T_world_object(gt_body), G0)
                truth[j].append(FrameGrasps(ids.astype(np.int64), gt))
                static[j].append(FrameGrasps(ids.astype(np.int64), G0))
                # A lost track's grasps are the last trusted ones, not to be followed: none.
                preds[j].append(FrameGrasps(ids.astype(np.int64), update.T_world_base)
                                if update.state != "lost" else
                                FrameGrasps(np.zeros(0, np.int64), np.zeros((0, 4, 4))))
        # One clip = one sequence; sessions' grasp ids are made distinct by an offset.
        def merged(per: list[list[FrameGrasps]]) -> list[FrameGrasps]:
            return [FrameGrasps(np.concatenate([s[k].ids + 1000 * j for j, s in enumerate(per)]),
                                np.concatenate([s[k].T_world_grasp for s in per]))
                    for k in range(FRAMES - 1)]

        for j, kind in enumerate(objects):
            e_t, e_r = identity_errors(preds[j], truth[j])
            rec.per_object.append({"kind": kind,
                                   "e_trans_cm": float(e_t.mean() * 100) if len(e_t) else None,
                                   "e_rot_deg": float(e_r.mean()) if len(e_r) else None})
        p, s_, t = merged(preds), merged(static), merged(truth)
        rec.mgta = clear_counts(p, t).mgta
        rec.mgta_static = clear_counts(s_, t).mgta
        e_t, e_r = identity_errors(p, t)
        if len(e_t):
            rec.e_trans_cm, rec.e_rot_deg = float(e_t.mean() * 100), float(e_r.mean())
        e_t, e_r = identity_errors(s_, t)
        rec.e_trans_static_cm, rec.e_rot_static_deg = float(e_t.mean() * 100), float(e_r.mean())
        return rec
    finally:
        for stream, *_ in streams:
            with contextlib.suppress(AdavlgError):
                stream.close()
        world.close()


def run_tracking_bench(client: GraspClient, hand: str, split: str, clips: int, seed: int,
                       profile: str, records_path: Path | None = None) -> list[ClipRecord]:
    """Clips of scene seeds ``seed`` .. ``seed + clips - 1``; resumable from ``records_path``."""
    done: dict[int, ClipRecord] = {}
    if records_path is not None and records_path.exists():
        for line in records_path.read_text().splitlines():
            r = json.loads(line)
            if (r["hand"], r["split"], r["profile"]) == (hand, split, profile):
                done[r["scene_seed"]] = ClipRecord(**r)
    generator = SceneGenerator(split, settings=GeneratorSettings(procedural_fraction=0.8))
    out: list[ClipRecord] = []
    t0 = time.monotonic()
    for s in range(seed, seed + clips):
        rec = done.get(s)
        if rec is None:
            try:
                rec = run_clip(client, hand, split, s, profile, generator)
            except AdavlgError as exc:
                if stack_down(exc):
                    print(file=sys.stderr)
                    raise
                rec = ClipRecord(split, s, profile, hand, 0, 0, 0, 0, 0, float("nan"),
                                 float("nan"), float("nan"), float("nan"), note=str(exc)[:200])
            if records_path is not None:
                append_record(records_path, rec)
        out.append(rec)
        valid = [r for r in out if r.tracked]
        mgta = np.mean([r.mgta for r in valid]) if valid else float("nan")
        print(f"\r  {profile:<8} {split:<10} clip {s - seed + 1:>3}/{clips}  MGTA {mgta:5.3f}  "
              f"{time.monotonic() - t0:6.0f} s", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    return out


def summarise(records: list[ClipRecord]) -> dict[str, Any]:
    valid = [r for r in records if r.tracked]
    frame_ms = [m for r in valid for m in r.frame_ms]
    latency = [m for r in valid for m in r.latency_ms]
    states: dict[str, int] = {}
    for r in valid:
        for k, v in r.states.items():
            states[k] = states.get(k, 0) + v

    def mean(values: list[float]) -> float:
        vals = [v for v in values if np.isfinite(v)]
        return float(np.mean(vals)) if vals else float("nan")

    first = records[0] if records else None
    return {
        "split": first.split if first else "", "profile": first.profile if first else "",
        "hand": first.hand if first else "", "clips": len(records), "clips_tracked": len(valid),
        "sessions": sum(r.tracked for r in valid),
        "mgta": mean([r.mgta for r in valid]),
        "e_trans_cm": mean([r.e_trans_cm for r in valid]),
        "e_rot_deg": mean([r.e_rot_deg for r in valid]),
        "e_rot_deg_asymmetric": mean([o["e_rot_deg"] for r in valid for o in r.per_object
                                      if o["e_rot_deg"] is not None
                                      and o["kind"] not in ROTATIONALLY_SYMMETRIC]),
        "e_rot_deg_symmetric": mean([o["e_rot_deg"] for r in valid for o in r.per_object
                                     if o["e_rot_deg"] is not None
                                     and o["kind"] in ROTATIONALLY_SYMMETRIC]),
        "static": {"mgta": mean([r.mgta_static for r in valid]),
                   "e_trans_cm": mean([r.e_trans_static_cm for r in valid]),
                   "e_rot_deg": mean([r.e_rot_static_deg for r in valid])},
        "update_rate_hz": 1000.0 / float(np.median(frame_ms)) if frame_ms else 0.0,
        "tracker_frame_ms_p50": float(np.median(frame_ms)) if frame_ms else 0.0,
        "latency_ms_p50": float(np.median(latency)) if latency else 0.0,
        "latency_ms_p95": float(np.percentile(latency, 95)) if latency else 0.0,
        "states": states,
    }


def table_markdown(rows: list[dict[str, Any]]) -> str:
    lines = ["| split | motion | clips tracked | sessions | MGTA | e_trans cm | e_rot ° "
             "(asymmetric / symmetric kinds) | static MGTA | static e_trans cm | update Hz | "
             "latency ms p50 / p95 | states |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        st = ", ".join(f"{k} {v}" for k, v in sorted(r["states"].items()))
        lines.append(
            f"| {r['split']} | {r['profile']} | {r['clips_tracked']}/{r['clips']} | "
            f"{r['sessions']} | {r['mgta']:.3f} | {r['e_trans_cm']:.2f} | {r['e_rot_deg']:.2f} "
            f"({r['e_rot_deg_asymmetric']:.2f} / {r['e_rot_deg_symmetric']:.2f}) | "
            f"{r['static']['mgta']:.3f} | {r['static']['e_trans_cm']:.2f} | "
            f"{r['update_rate_hz']:.1f} | {r['latency_ms_p50']:.0f} / "
            f"{r['latency_ms_p95']:.0f} | {st} |")
    return "\n".join(lines)


