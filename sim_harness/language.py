"""Language-guided target grasping (paper Table 3) in PyBullet, through the public API.

Per scene, up to ``per_scene`` procedural objects are named in an instruction (templates
below, each with the part a person would hold); the robot sends the views and the instruction
in mode ``functional`` and executes the top grasp. A trial succeeds when the grasped object is
the named one and it is lifted (the paper's criterion). Also recorded: whether the plan's
contact lies on the expected part, and the reasoner's and grounding's answers.

Ground truth (which body is the target, part labels of its mesh) is used only to score.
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
from sim_harness.geometry import point_mesh_distance
from sim_harness.loop import append_record, stack_down, target_body, views_from_frames
from sim_harness.objects import RANDOM_URDF
from sim_harness.scenes import GeneratorSettings, SceneGenerator, load_scene_world

# kind -> (instruction, parts of the object's mesh a correct grasp holds); the object is named
# as people name it, not by the simulator's kind.
TEMPLATES: dict[str, tuple[tuple[str, frozenset[str]], ...]] = {
    "mug": (("grasp the mug to pour water", frozenset({"handle"})),
            ("hand me the mug", frozenset({"body"}))),
    "cup": (("pick up the cup and drink from it", frozenset({"body", "rim"})),),
    "bowl": (("carry the bowl to the sink", frozenset({"body", "base"})),),
    "bottle": (("pour some juice from the bottle", frozenset({"body"})),
               ("open the bottle", frozenset({"cap"}))),
    "pan": (("pick up the frying pan to cook", frozenset({"handle"})),),
    "hammer": (("use the hammer to drive a nail", frozenset({"handle"})),
               ("hand me the hammer", frozenset({"head"}))),
    "knife": (("use the knife to cut the bread", frozenset({"handle"})),
              ("hand me the knife safely", frozenset({"blade"}))),
    "spatula": (("flip the pancake with the spatula", frozenset({"handle"})),),
    "screwdriver": (("tighten the screw with the screwdriver", frozenset({"handle"})),),
    "box": (("pick up the box", frozenset({"body"})),),
    "can": (("drink from the can", frozenset({"body"})),),
    "ball": (("throw the ball", frozenset({"body"})),),
}
LEVEL = "random"


@dataclass
class LanguageRecord:
    hand: str
    split: str
    scene_seed: int
    target_index: int  # which object of the scene was named
    target_kind: str
    instruction: str
    outcome: str  # success / wrong_object / no_candidate / initial_collision / dropped / ...
    grasped_kind: str = ""
    contact_part: str = ""
    part_ok: bool = False
    inferred_object: str = ""
    inferred_part: str = ""
    inferred_types: list[str] = field(default_factory=list)
    grasp_type: str = ""
    score: float = 0.0  # the executed grasp's score (beta when the scorer ranked)
    lift_height_m: float = 0.0
    plan_ms: float = 0.0
    request_id: str = ""
    instance_id: int = 0  # the perceived instance grounding chose
    empty_reason: str = ""  # why the plan had no grasp
    grounding_note: str = ""  # grounding's step: ambiguity, fallbacks taken


def contact_part(world: Any, body: int, contact_m: np.ndarray) -> str:
    """The part of ``body`` whose ground-truth surface is nearest the contact point (by
    distance to each part's faces: a box handle has only 8 vertices)."""
    mesh, labels = world.object_mesh_world(body)
    names = world.objects[body].part_names
    face_part = labels[mesh.faces[:, 0]]
    d = [float(point_mesh_distance(contact_m[None], mesh.submesh(
        [np.flatnonzero(face_part == k)], append=True))[0]) if (face_part == k).any() else np.inf
        for k in range(len(names))]
    return names[int(np.argmin(d))]


def instruction_for(kind: str, seed: int, index: int) -> tuple[str, frozenset[str]]:
    """The instruction naming object ``index`` of scene ``seed``, and the parts it asks for."""
    templates = TEMPLATES[kind]
    return templates[(seed + index) % len(templates)]


def run_trial(client: GraspClient, asset: HandAsset, split: str, seed: int, index: int,
              scene: Any) -> LanguageRecord:
    kind = scene.objects[index].spec.kind
    instruction, parts = instruction_for(kind, seed, index)
    rec = LanguageRecord(asset.name, split, seed, index, kind, instruction, "no_candidate")
    world = load_scene_world(scene)
    try:
        target = world.object_ids[index]
        frames = [render(world.client_id, c) for c in scene.cameras]
        t0 = time.perf_counter()
        result = client.plan(views_from_frames(frames), asset.name, instruction=instruction,
                             max_candidates=16)
        rec.plan_ms = (time.perf_counter() - t0) * 1000
        rec.request_id = result.request_id
        rec.inferred_object, rec.inferred_part = result.target_object, result.functional_part
        rec.inferred_types = result.inferred_grasp_types
        rec.instance_id, rec.empty_reason = result.target_instance_id, result.empty_reason
        rec.grounding_note = "; ".join(st["answer"] for st in result.reasoning
                                       if st["name"] == "grounding")
        if not len(result):
            return rec
        g = result.grasps[0]
        rec.grasp_type, rec.score = g.grasp_type, g.score
        contact = np.array([g.source.contact_point_m.x, g.source.contact_point_m.y,
                            g.source.contact_point_m.z])
        body = target_body(world, contact)
        rec.grasped_kind = world.objects[body].spec.kind
        rec.contact_part = contact_part(world, body, contact)
        rec.part_ok = body == target and rec.contact_part in parts
        if body != target:
            rec.outcome = "wrong_object"
            return rec
        obstacles = [world.table_id, world.plane_id, *(b for b in world.object_ids if b != body)]
        outcome = execute_grasp(world.client_id, asset, GraspCommand.from_proto(g), body,
                                obstacles)
        rec.outcome, rec.lift_height_m = outcome.outcome, outcome.lift_height_m
        return rec
    finally:
        world.close()


def run_language_bench(client: GraspClient, hand: str, split: str, scenes: int, seed: int,
                       per_scene: int = 3, records_path: Path | None = None,
                       ) -> tuple[dict[str, Any], list[LanguageRecord]]:
    """Scenes ``seed`` .. ``seed + scenes - 1``; resumable from ``records_path`` (JSON lines)."""
    asset = HandAsset.from_api(client.get_hand(hand))
    done: dict[tuple[int, int], LanguageRecord] = {}
    if records_path is not None and records_path.exists():
        for line in records_path.read_text().splitlines():
            r = json.loads(line)
            if (r["hand"], r["split"]) == (hand, split):
                done[(r["scene_seed"], r["target_index"])] = LanguageRecord(**r)
    generator = SceneGenerator(split, settings=GeneratorSettings(procedural_fraction=0.8))
    records: list[LanguageRecord] = []
    t0 = time.monotonic()
    for s in range(seed, seed + scenes):
        scene = None
        for index in range(per_scene):
            rec = done.get((s, index))
            if rec is None:
                scene = scene or generator.generate(LEVEL, s)
                if index >= len(scene.objects) or scene.objects[index].spec.kind == RANDOM_URDF:
                    continue  # unnamed objects (random meshes) get no instruction
                kind = scene.objects[index].spec.kind
                if sum(o.spec.kind == kind for o in scene.objects) > 1:
                    continue  # "the cup" of two cups names neither
                try:
                    rec = run_trial(client, asset, split, s, index, scene)
                except AdavlgError as exc:
                    if stack_down(exc):
                        print(file=sys.stderr)
                        raise
                    kind = scene.objects[index].spec.kind
                    rec = LanguageRecord(hand, split, s, index, kind,
                                         instruction_for(kind, s, index)[0], "no_candidate",
                                         request_id=exc.request_id, empty_reason=str(exc))
                if records_path is not None:
                    append_record(records_path, rec)
            records.append(rec)
            wins = sum(r.outcome == "success" for r in records)
            print(f"\r  {hand:<9} scene {s - seed + 1:>3}/{scenes}  trials {len(records):>3}  "
                  f"success {wins / len(records):6.1%}  last {rec.outcome:<17} "
                  f"{time.monotonic() - t0:6.0f} s", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    return summarise(records), records


def summarise(records: list[LanguageRecord]) -> dict[str, Any]:
    n = len(records)
    first = records[0] if records else None
    outcomes: dict[str, int] = {}
    for r in records:
        outcomes[r.outcome] = outcomes.get(r.outcome, 0) + 1
    return {
        "hand": first.hand if first else "", "split": first.split if first else "",
        "scenes": len({r.scene_seed for r in records}), "trials": n,
        "success_rate": sum(r.outcome == "success" for r in records) / n if n else 0.0,
        "object_accuracy": sum(r.grasped_kind != "" and r.outcome != "wrong_object"
                               for r in records) / n if n else 0.0,
        "part_accuracy": sum(r.part_ok for r in records) / n if n else 0.0,
        "outcomes": outcomes,
        "plan_ms_p50": float(np.median([r.plan_ms for r in records])) if n else 0.0,
    }


def table_markdown(rows: list[dict[str, Any]]) -> str:
    lines = ["| hand | split | scenes | trials | success | right object | on the part | "
             "plan ms p50 | outcomes |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        outcomes = ", ".join(f"{k} {v}" for k, v in sorted(r["outcomes"].items()))
        lines.append(f"| {r['hand']} | {r['split']} | {r['scenes']} | {r['trials']} | "
                     f"{r['success_rate']:.1%} | {r['object_accuracy']:.1%} | "
                     f"{r['part_accuracy']:.1%} | {r['plan_ms_p50']:.0f} | {outcomes} |")
    return "\n".join(lines)
