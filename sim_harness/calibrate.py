"""Per-grasp-type reliability of a hand, measured by trial and error on training objects.

For each training scene and each grasp type of the hand, the best candidate of that type is
executed; the success counts become a smoothed prior the gateway multiplies into the CGR
probability until the learned scorer is available. Training split only (binding splits).
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np

from adavlg.client import AdavlgError, GraspClient
from sim_harness.cameras import render
from sim_harness.execution import GraspCommand, HandAsset, execute_grasp
from sim_harness.loop import stack_down, target_body, views_from_frames
from sim_harness.scenes import generate_scene, load_scene_world


def calibrate_hand(client: GraspClient, hand: str, scenes: int, seed: int, level: str = "loose",
                   ) -> dict[str, dict[str, int]]:
    info = client.get_hand(hand)
    asset = HandAsset.from_api(info)
    types = [t["name"] for t in info["grasp_types"]]
    counts = {t: {"trials": 0, "successes": 0} for t in types}
    t0 = time.monotonic()
    for i in range(scenes):
        scene = generate_scene("train", level, seed + i)
        world = load_scene_world(scene)
        try:
            views = views_from_frames([render(world.client_id, c) for c in scene.cameras])
        finally:
            world.close()
        for t in types:
            try:
                res = client.plan(views, hand, grasp_types=[t], max_candidates=4)
            except AdavlgError as exc:
                if stack_down(exc):  # not a failed trial of this type: no trial at all
                    raise
                continue
            if not len(res):
                continue
            g = res.grasps[0]
            world = load_scene_world(scene)
            try:
                contact = [g.source.contact_point_m.x, g.source.contact_point_m.y,
                           g.source.contact_point_m.z]
                body = target_body(world, np.array(contact))
                obstacles = [world.table_id, world.plane_id,
                             *(b for b in world.object_ids if b != body)]
                out = execute_grasp(world.client_id, asset, GraspCommand.from_proto(g), body,
                                    obstacles)
            finally:
                world.close()
            counts[t]["trials"] += 1
            counts[t]["successes"] += int(out.success)
        print(f"\r  {hand:<9} {i + 1:>3}/{scenes} scenes  {time.monotonic() - t0:5.0f} s", end="",
              file=sys.stderr, flush=True)
    print(file=sys.stderr)
    return counts


def priors_from_counts(counts: dict[str, dict[str, int]]) -> dict[str, float]:
    """Laplace-smoothed success rate per type (an untried type gets 0.5)."""
    return {t: (c["successes"] + 1) / (c["trials"] + 2) for t, c in counts.items()}


def calibration_document(results: dict[str, dict[str, dict[str, int]]], scenes: int, seed: int,
                         provenance: dict[str, Any], level: str) -> dict[str, Any]:
    return {"bench": "type_priors", "split": "train", "level": level, "scenes": scenes,
            "seed": seed, **provenance,
            "hands": {h: {"counts": c, "priors": priors_from_counts(c)}
                      for h, c in results.items()}}
