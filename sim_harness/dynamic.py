"""Dynamic grasping: grasp success on a moving object, through the public API.

Per scene one object is chosen (by a pixel of it, as a user clicks it); the robot plans with
``TrackGrasp`` on the first frame, then the scene moves and the robot streams frames for
``tracking.FRAMES - 1`` updates; the object then stops and the robot executes:
- ``tracked``: the top grasp as the last update moved it (g_t = T_0->t g_0);
- ``static``: the top grasp of the first plan, unmoved (no temporal prior);
- ``replan``: the top grasp of a fresh plan on the last frame (the upper bound a robot gets
  when it can stop and plan again; costs a full plan per frame).

Motions: ``conveyor`` (2-5 cm/s with a slow turn, the paper's real-robot conveyor) and
``push`` (the object still, then one 3-5 cm, 15-25 deg shove at frame 3: the paper's
"translation + rotation" disturbance). A trial succeeds when the object is lifted (the
execution protocol of `sim_harness.execution`). Ground truth picks the target and scores.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from adavlg.client import AdavlgError, GraspClient
from sim_harness.cameras import render
from sim_harness.execution import GraspCommand, HandAsset, execute_grasp
from sim_harness.loop import append_record, stack_down, target_body, views_from_frames
from sim_harness.scenes import GeneratorSettings, SceneGenerator, load_scene_world
from sim_harness.tracking import FRAME_DT_S, FRAMES, LEVEL, pick_pixel, place_objects
from sim_harness.tracking import scene_motion as turn_and_move

MOTIONS = ("conveyor", "push")
POLICIES = ("tracked", "static", "replan")


@dataclass
class DynamicRecord:
    hand: str
    split: str
    scene_seed: int
    motion: str
    target_kind: str = ""
    outcomes: dict[str, str] = field(default_factory=dict)  # policy -> outcome
    final_state: str = ""
    shift_m: float = 0.0  # how far the target moved (its centroid)
    turn_deg: float = 0.0
    note: str = ""


def motion_of(motion: str, rng: np.random.Generator,
              centre_m: np.ndarray) -> list[np.ndarray]:
    """World motions M_k (k = 1 .. FRAMES - 1) applied to every object of the scene."""
    out = []
    if motion == "conveyor":
        speed = rng.uniform(0.02, 0.05)
        heading = rng.uniform(0, 2 * np.pi)
        v = speed * np.array([np.cos(heading), np.sin(heading), 0.0])
        w = np.radians(rng.uniform(5, 15) * rng.choice([-1.0, 1.0]))
        return [turn_and_move(k * FRAME_DT_S, centre_m, v, w) for k in range(1, FRAMES)]
    shove = rng.uniform(0.03, 0.05)
    heading = rng.uniform(0, 2 * np.pi)
    d = shove * np.array([np.cos(heading), np.sin(heading), 0.0])
    turn = np.radians(rng.uniform(15, 25) * rng.choice([-1.0, 1.0]))
    pushed = turn_and_move(1.0, centre_m, d, turn)
    for k in range(1, FRAMES):
        out.append(pushed if k >= 3 else np.eye(4))
    return out


def run_trial(client: GraspClient, asset: HandAsset, split: str, seed: int, motion: str,
              generator: SceneGenerator) -> DynamicRecord:
    rec = DynamicRecord(asset.name, split, seed, motion)
    rng = np.random.default_rng([seed, 777])
    scene = generator.generate(LEVEL, seed)
    world = load_scene_world(scene)
    try:
        bodies = list(world.object_ids)
        frames = [render(world.client_id, c) for c in scene.cameras]
        T0 = {b: world.T_world_object(b) for b in bodies}
        for i in rng.permutation(len(bodies)):
            pixel = pick_pixel(frames, bodies[int(i)])
            if pixel is None:
                continue
            try:
                stream = client.track(views_from_frames(frames), asset.name, target_pixel=pixel,
                                      max_candidates=16)
            except AdavlgError as exc:
                if exc.status != "INVALID_ARGUMENT":
                    raise
                continue
            if stream.tracking:
                break
            stream.close()
        else:
            rec.note = "no object had grasps"
            return rec
        with stream:
            g0 = stream.plan.grasps[0]
            c = g0.source.contact_point_m
            body = target_body(world, np.array([c.x, c.y, c.z]))
            rec.target_kind = world.objects[body].spec.kind
            centre = np.mean([T0[b][:3, 3] for b in bodies], axis=0) * [1, 1, 0]
            update = None
            for M in motion_of(motion, rng, centre):
                place_objects(world, T0, M)
                last_frames = [render(world.client_id, cam) for cam in scene.cameras]
                stream.send(views_from_frames(last_frames))
                update = stream.recv()
        assert update is not None
        rec.final_state = update.state
        moved = world.T_world_object(body) @ np.linalg.inv(T0[body])
        rec.shift_m = float(np.linalg.norm(moved[:3, :3] @ T0[body][:3, 3] + moved[:3, 3]
                                           - T0[body][:3, 3]))
        rec.turn_deg = float(np.degrees(np.arccos(np.clip((np.trace(moved[:3, :3]) - 1) / 2,
                                                          -1, 1))))
        final = {b: world.T_world_object(b) for b in bodies}
        try:
            replan = client.plan(views_from_frames(last_frames), asset.name,
                                 target_pixel=pick_pixel(last_frames, body) or pixel,
                                 max_candidates=16).grasps[:1]
        except AdavlgError as exc:
            if exc.status != "INVALID_ARGUMENT":  # the pixel fell off the fused cloud
                raise
            replan = []
        commands = {"tracked": update.grasps[0] if update.state != "lost" else None,
                    "static": g0, "replan": replan[0] if replan else None}
        for policy in POLICIES:
            g = commands[policy]
            if g is None:
                rec.outcomes[policy] = "lost" if policy == "tracked" else "no_candidate"
                continue
            place_objects(world, final)
            obstacles = [world.table_id, world.plane_id, *(b for b in bodies if b != body)]
            result = execute_grasp(world.client_id, asset, GraspCommand.from_proto(g), body,
                                   obstacles)
            rec.outcomes[policy] = result.outcome
        return rec
    finally:
        world.close()


def run_dynamic_bench(client: GraspClient, hand: str, split: str, scenes: int, seed: int,
                      motion: str, records_path: Path | None = None) -> list[DynamicRecord]:
    """Scenes ``seed`` .. ``seed + scenes - 1``; resumable from ``records_path``."""
    asset = HandAsset.from_api(client.get_hand(hand))
    done: dict[int, DynamicRecord] = {}
    if records_path is not None and records_path.exists():
        for line in records_path.read_text().splitlines():
            r = json.loads(line)
            if (r["hand"], r["split"], r["motion"]) == (hand, split, motion):
                done[r["scene_seed"]] = DynamicRecord(**r)
    generator = SceneGenerator(split, settings=GeneratorSettings(procedural_fraction=0.8))
    out: list[DynamicRecord] = []
    t0 = time.monotonic()
    for s in range(seed, seed + scenes):
        rec = done.get(s)
        if rec is None:
            try:
                rec = run_trial(client, asset, split, s, motion, generator)
            except AdavlgError as exc:
                if stack_down(exc):
                    print(file=sys.stderr)
                    raise
                rec = DynamicRecord(hand, split, s, motion, note=str(exc)[:200])
            if records_path is not None:
                append_record(records_path, rec)
        out.append(rec)
        rates = summarise(out)["success"]
        print(f"\r  {hand:<9} {motion:<8} scene {s - seed + 1:>3}/{scenes}  "
              + "  ".join(f"{p} {rates[p]:5.1%}" for p in POLICIES)
              + f"  {time.monotonic() - t0:6.0f} s", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    return out


def summarise(records: list[DynamicRecord]) -> dict[str, Any]:
    trials = [r for r in records if r.outcomes]
    n = len(trials)
    first = records[0] if records else None
    return {
        "hand": first.hand if first else "", "split": first.split if first else "",
        "motion": first.motion if first else "", "scenes": len(records), "trials": n,
        "success": {p: sum(r.outcomes.get(p) == "success" for r in trials) / n if n else 0.0
                    for p in POLICIES},
        "outcomes": {p: dict(sorted(_count(r.outcomes.get(p, "") for r in trials).items()))
                     for p in POLICIES},
        "lost_at_end": sum(r.final_state == "lost" for r in trials),
        "mean_shift_cm": float(np.mean([r.shift_m for r in trials]) * 100) if n else 0.0,
        "mean_turn_deg": float(np.mean([r.turn_deg for r in trials])) if n else 0.0,
    }


def _count(values: Any) -> dict[str, int]:
    out: dict[str, int] = {}
    for v in values:
        out[v] = out.get(v, 0) + 1
    return out


def table_markdown(rows: list[dict[str, Any]]) -> str:
    lines = ["| hand | split | motion | trials | moved cm / deg | tracked | static | replan | "
             "tracked outcomes |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        oc = ", ".join(f"{k} {v}" for k, v in r["outcomes"]["tracked"].items())
        s = r["success"]
        lines.append(f"| {r['hand']} | {r['split']} | {r['motion']} | {r['trials']} | "
                     f"{r['mean_shift_cm']:.1f} / {r['mean_turn_deg']:.0f} | "
                     f"{s['tracked']:.1%} | {s['static']:.1%} | {s['replan']:.1%} | {oc} |")
    return "\n".join(lines)
