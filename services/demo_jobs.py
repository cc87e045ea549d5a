"""The main job `make demo` runs against a live stack, through the public SDK only.

A seeded held-out cluttered scene is made in the PyBullet harness; its five RGB-D views go to
``POST /v1/grasps`` (mode ``cluttered``, no oracle input); the best grasp is executed for each
built-in hand, Allegro first. Outcomes and per-stage timings are printed and PNGs written: the
scene with the chosen grasp drawn, and the executed lift. Then mode ``functional``: three
instructions on a held-out scene of a mug, a knife and a bottle, one per multi-finger hand.
Last, mode ``dynamic``: the mug instruction planned, then that scene carried on a conveyor
while the grasps follow it over gRPC ``TrackGrasp``.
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


DYNAMIC_TASK = ("dh3", "grasp the mug to pour water")


def dynamic_job(client: GraspClient, out_dir: Path) -> int:
    """Mode dynamic: the functional plan, then the scene on a conveyor (4 cm/s, turning
    10 deg/s) for six frames at 5 Hz; each update's grasps against the true motion, and the
    tracked top grasp executed where the mug ended up."""
    from sim_harness.tracking import FRAME_DT_S, FRAMES, place_objects, scene_motion
    from sim_harness.tracking_metrics import ground_truth_grasps, pose_errors

    hand, instruction = DYNAMIC_TASK
    if hand not in {h["name"] for h in client.list_hands()}:
        return 0
    scene = SceneGenerator(DEMO_SPLIT).generate(DEMO_LEVEL, FUNCTIONAL_SEED, objects=[
        ObjectSpec(kind, seed, DEMO_SPLIT) for kind, seed in FUNCTIONAL_OBJECTS])
    print(f"\ndemo: mode dynamic (gRPC TrackGrasp), the same scene on a conveyor; {hand}, "
          f"\"{instruction}\"; oracle inputs: none\n")
    world = load_scene_world(scene)
    try:
        frames = [render(world.client_id, c) for c in scene.cameras]
        bodies = list(world.object_ids)
        T0 = {b: world.T_world_object(b) for b in bodies}
        try:
            stream = client.track(views_from_frames(frames), hand, instruction=instruction,
                                  max_candidates=16)
        except AdavlgError as exc:
            print(f"  error: {exc}")
            return 1
        with stream:
            plan = stream.plan
            if not stream.tracking:
                print(f"  no grasp to track ({plan.empty_reason})")
                return 0
            g0 = plan.grasps[0]
            c = g0.source.contact_point_m
            body = target_body(world, np.array([c.x, c.y, c.z]))
            print(f"  plan: {len(plan)} grasps on the {world.objects[body].spec.kind} "
                  f"({plan.target_object!r}, part {plan.functional_part!r}) in "
                  f"{plan.total_ms:.0f} ms")
            centre = np.mean([T0[b][:3, 3] for b in bodies], axis=0) * [1, 1, 0]
            update = None
            for k in range(1, FRAMES):
                place_objects(world, T0, scene_motion(k * FRAME_DT_S, centre,
                                                      np.array([0.04, 0.0, 0.0]),
                                                      np.radians(10.0)))
                frames = [render(world.client_id, cam) for cam in scene.cameras]
                stream.send(views_from_frames(frames), stamp_s=k * FRAME_DT_S)
                update = stream.recv()
                if update is None:
                    print("  the stream ended early")
                    return 1
                truth = ground_truth_grasps(T0[body], world.T_world_object(body),
                                            plan.T_world_base[:1])
                e_t, e_r = pose_errors(update.T_world_base[:1], truth)
                print(f"  frame {update.seq}: {update.state:<10} confidence "
                      f"{update.confidence:.2f}  top grasp off by {e_t[0] * 100:.2f} cm / "
                      f"{e_r[0]:.1f} deg  (tracker {update.stage_ms.get('frame', 0):.0f} ms)")
        assert update is not None
        if update.state == "lost":
            print("  the track was lost: the robot would not follow")
            return 0
        asset = HandAsset.from_api(client.get_hand(hand))
        command = GraspCommand.from_proto(update.grasps[0])
        picture = out_dir / f"{hand}_dynamic.png"
        draw_grasp_png(world, asset, command, frames, picture, command.T_world_base[:3, 3])
        obstacles = [world.table_id, world.plane_id, *(b for b in bodies if b != body)]
        outcome = execute_grasp(world.client_id, asset, command, body, obstacles)
        print(f"  tracked top grasp executed after the mug moved: {outcome.outcome}, lift "
              f"{outcome.lift_height_m:+.3f} m; picture: {picture}")
        return 0
    finally:
        world.close()
