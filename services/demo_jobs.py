"""The main job `make demo` runs against a live stack, through the public SDK only.

A seeded held-out cluttered scene is made in the PyBullet harness; its five RGB-D views go to
``POST /v1/grasps`` (mode ``cluttered``, no oracle input); the best grasp is executed for each
built-in hand, Allegro first. Outcomes and per-stage timings are printed and PNGs written: the
scene with the chosen grasp drawn, and the executed lift. Then mode ``functional``: three
instructions on a held-out scene of a mug, a knife and a bottle, one per multi-finger hand.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from adavlg.client import AdavlgError, GraspClient
from sim_harness.cameras import render
from sim_harness.execution import ExecutionOptions, GraspCommand, HandAsset, execute_grasp
from sim_harness.language import contact_part
from sim_harness.loop import (
    draw_grasp_png,
    picture_cameras,
    render_pictures,
    save_viewer_page,
    target_body,
    views_from_frames,
)
from sim_harness.objects import ObjectSpec
from sim_harness.scenes import SceneGenerator, generate_scene, load_scene_world

DEMO_SPLIT, DEMO_LEVEL, DEMO_SEED = "heldout", "random", 1_000_003
DEMO_HANDS = ("allegro", "inspire", "dh3", "parallel")
FUNCTIONAL_SEED = 1_000_007
FUNCTIONAL_OBJECTS = (("mug", 20_003), ("knife", 20_004), ("bottle", 20_005))
FUNCTIONAL_TASKS = (("dh3", "grasp the mug to pour water"), ("allegro", "hand me the knife safely"),
                    ("inspire", "pour some juice from the bottle"))


def main_job(client: GraspClient, out_dir: Path) -> int:
    scene = generate_scene(DEMO_SPLIT, DEMO_LEVEL, DEMO_SEED)
    kinds = ", ".join(o.spec.kind for o in scene.objects)
    print(f"\ndemo: {DEMO_SPLIT} scene '{DEMO_LEVEL}' seed {DEMO_SEED}: {len(scene.objects)} "
          f"objects ({kinds}); {len(scene.cameras)} views "
          f"{scene.cameras[0].intrinsics.width}x{scene.cameras[0].intrinsics.height}; "
          "oracle inputs: none\n")
    served = {h["name"] for h in client.list_hands()}
    failures = 0
    for hand in (h for h in DEMO_HANDS if h in served):
        world = load_scene_world(scene)
        try:
            frames = [render(world.client_id, c) for c in scene.cameras]
            try:
                result = client.plan(views_from_frames(frames), hand, max_candidates=64)
            except AdavlgError as exc:
                print(f"  {hand:<9} error: {exc}")
                failures += 1
                continue
            stages = ", ".join(f"{k} {v:.0f}" for k, v in sorted(result.stage_ms.items())
                               if "." not in k)
            if not len(result):
                print(f"  {hand:<9} no grasp ({result.empty_reason}); stage ms: {stages}")
                failures += hand == "allegro"
                continue
            viewer, why = save_viewer_page(client, result.request_id, out_dir / f"{hand}_plan.html")
            g = result.grasps[0]
            command = GraspCommand.from_proto(g)
            asset = HandAsset.from_api(client.get_hand(hand))
            contact = np.array([g.source.contact_point_m.x, g.source.contact_point_m.y,
                                g.source.contact_point_m.z])
            body = target_body(world, contact)
            grasp_png = out_dir / f"{hand}_grasp.png"
            draw_grasp_png(world, asset, command, frames, grasp_png, contact)
            # after the hold the hand (and what it holds) is lift_m higher
            lift = np.array([0.0, 0.0, ExecutionOptions().lift_m])
            lifted = picture_cameras(frames, contact + lift)
            lift_png = out_dir / f"{hand}_lift.png"
            obstacles = [world.table_id, world.plane_id,
                         *(b for b in world.object_ids if b != body)]
            outcome = execute_grasp(
                world.client_id, asset, command, body, obstacles,
                after_hold=lambda w=world, c=lifted, path=lift_png: render_pictures(w, c, path))
            print(f"  {hand:<9} {outcome.outcome:<17} {g.grasp_type:<20} score {g.score:.2f} "
                  f"on {world.objects[body].spec.kind:<12} lift {outcome.lift_height_m:+.3f} m"
                  f" | {len(result)} grasps, ranking {result.ranking}, plan {result.total_ms:.0f}"
                  f" ms ({stages})")
            print(f"  {'':<9} pictures: {grasp_png}, {lift_png}" if lift_png.exists() else
                  f"  {'':<9} picture: {grasp_png}")
            print(f"  {'':<9} 3-D view of the plan: {viewer or f'none ({why})'}")
            failures += hand == "allegro" and not outcome.success
        finally:
            world.close()
    return 1 if failures else 0



def functional_job(client: GraspClient, out_dir: Path) -> int:
    """Instructions -> the reasoner's object, part and types -> grounded grasps, executed."""
    scene = SceneGenerator(DEMO_SPLIT).generate(DEMO_LEVEL, FUNCTIONAL_SEED, objects=[
        ObjectSpec(kind, seed, DEMO_SPLIT) for kind, seed in FUNCTIONAL_OBJECTS])
    print(f"\ndemo: mode functional, {DEMO_SPLIT} scene seed {FUNCTIONAL_SEED} "
          f"({', '.join(k for k, _ in FUNCTIONAL_OBJECTS)}); oracle inputs: none\n")
    served = {h["name"] for h in client.list_hands()}
    errors = 0
    for hand, instruction in FUNCTIONAL_TASKS:
        if hand not in served:
            continue
        world = load_scene_world(scene)
        try:
            frames = [render(world.client_id, c) for c in scene.cameras]
            try:
                result = client.plan(views_from_frames(frames), hand, instruction=instruction,
                                     max_candidates=16)
            except AdavlgError as exc:
                print(f"  {hand:<9} error: {exc}")
                errors += 1
                continue
            print(f"  {hand:<9} \"{instruction}\" -> object {result.target_object!r}, part "
                  f"{result.functional_part!r}, types {', '.join(result.inferred_grasp_types)}")
            if not len(result):
                print(f"  {'':<9} no grasp ({result.empty_reason})")
                continue
            g = result.grasps[0]
            contact = np.array([g.source.contact_point_m.x, g.source.contact_point_m.y,
                                g.source.contact_point_m.z])
            body = target_body(world, contact)
            part = contact_part(world, body, contact)
            asset = HandAsset.from_api(client.get_hand(hand))
            command = GraspCommand.from_proto(g)
            picture = out_dir / f"{hand}_functional.png"
            draw_grasp_png(world, asset, command, frames, picture, contact)
            viewer, _ = save_viewer_page(client, result.request_id,
                                         out_dir / f"{hand}_functional_plan.html")
            obstacles = [world.table_id, world.plane_id,
                         *(b for b in world.object_ids if b != body)]
            outcome = execute_grasp(world.client_id, asset, command, body, obstacles)
            print(f"  {'':<9} {outcome.outcome:<17} {g.grasp_type:<20} on the "
                  f"{world.objects[body].spec.kind}'s {part}, lift "
                  f"{outcome.lift_height_m:+.3f} m | plan {result.total_ms:.0f} ms "
                  f"(reasoner {result.stage_ms.get('reasoner', 0):.0f}, grounding "
                  f"{result.stage_ms.get('grounding', 0):.0f})")
            print(f"  {'':<9} picture: {picture}; 3-D view: {viewer or 'none'}")
        finally:
            world.close()
    return 1 if errors else 0
