"""Decision-model data by trial and error (`adavlg scorer gen-data`), sharded and resumable.

A shard = one (hand, training object): the object is dropped on the table and settled,
antipodal CGRs are sampled on its ground-truth surface (training data, not the product path),
the mapper turns them into candidates of every grasp type, and up to ``per_shard`` of them,
balanced across types, run the perturbation protocol. Each shard is a JSON-lines file of
compact trial records; the HOI is recomputed from them (object spec + pose + grasp). Shards
already on disk are skipped, so an interrupted run resumes. Runs on Ray: local by default, a
cluster with ``--address``.
"""

from __future__ import annotations

import collections
import json
import sys
import time
import zlib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from sim_harness.execution import ExecutionOptions


@dataclass
class TrialRecord:
    hand: str
    object_kind: str
    object_seed: int
    object_position_m: list[float]
    object_orientation_xyzw: list[float]
    grasp_type: str
    width_m: float
    depth_m: float
    T_world_base: list[list[float]]
    q_full: list[float]
    q_preshape: list[float]
    label: int
    translation_m: float
    rotation_deg: float
    cgr_probability: float = float("nan")  # the analytic baseline's score (older shards: NaN)
    candidate_rank: int = -1  # position in the mapper's ranking (0 = its best)
    # the cloud the candidates were planned on: "rendered" (what the rig sees, as in a served
    # request) or "mesh" (the complete surface; every shard before the field existed)
    candidates_from: str = "mesh"
    # the other objects of a cluttered scene (kind, seed, position_m, orientation_xyzw), which
    # hide part of the target from the cameras and stand in the hand's way; empty: the object
    # was alone on the table (every shard before the field existed)
    neighbours: list[dict[str, Any]] = field(default_factory=list)
    scene_level: str = ""  # the clutter level of that scene ("" when alone)
    # which labelling protocol (sim_harness.trials.PROTOCOL) made the label: "perturbation/1"
    # (every shard before the field existed) took the hand's grip after the lift, so an object
    # the hand left on the table counted as held; "perturbation/2" requires it to come up
    protocol: str = "perturbation/1"
    rise_m: float = float("nan")  # how far the object rose with the hand (perturbation/2)


def balanced_order(type_index: np.ndarray, n_types: int, limit: int,
                   rng: np.random.Generator, top_fraction: float = 0.5) -> list[int]:
    """Candidate indices round-robin over grasp types.

    ``type_index`` is in the mapper's ranking order (best first). Within a type, a pick is
    the best remaining candidate with probability ``top_fraction``, else a uniformly random
    one: uniform picks alone are mostly failures for the dexterous hands (12-15 % positive),
    while the product asks the scorer to separate exactly the well-ranked ones.
    """
    groups = [list(np.flatnonzero(type_index == t)) for t in range(n_types)]
    order: list[int] = []
    while len(order) < limit and any(groups):
        for g in groups:
            if g and len(order) < limit:
                j = 0 if rng.random() < top_fraction else int(rng.integers(len(g)))
                order.append(int(g.pop(j)))
    return order


# Perception gives the points this close to the table top to the table (fusion.fuse_views).
TABLE_BAND_M = 0.005


def rendered_object_cloud(world: Any, body: int) -> tuple[np.ndarray, np.ndarray]:
    """What perception would make of ``body`` in ``world``: the default camera rig renders
    it, its pixels (picked by the renderer's segmentation: this is training data) are
    back-projected and fused as a request's views are (3 mm voxels, no points within
    TABLE_BAND_M of the table top, outliers removed, k-NN normals toward the seeing camera).
    Points [N, 3] and unit normals [N, 3], world frame. Whatever else is in ``world`` hides
    part of it, as neighbours do in a cluttered scene."""
    return rendered_clouds(world, [body])[0]


def rig_frames(world: Any) -> list[Any]:
    """The default camera rig's frames of ``world`` (`sim_harness.cameras.Frame`)."""
    from sim_harness.cameras import RigSpec, make_rig

    return [world.render(cam) for cam in make_rig(RigSpec(), world.table.top_z_m)]


def rendered_clouds(world: Any, bodies: list[int], frames: list[Any] | None = None,
                    ) -> list[tuple[np.ndarray, np.ndarray]]:
    """`rendered_object_cloud` of each of ``bodies`` from one rendering of the rig
    (``frames``, when the caller has rendered it already)."""
    from services.perception.core import PerceptionOptions
    from services.perception.fusion import object_surface, voxel_downsample
    from sim_harness.cameras import backproject

    frames = rig_frames(world) if frames is None else frames
    cameras = [f.camera for f in frames]
    centres = np.stack([c.T_world_camera[:3, 3] for c in cameras])
    out = []
    for body in bodies:
        pts, views = [], []
        for i, (cam, frame) in enumerate(zip(cameras, frames, strict=True)):
            p = backproject(frame.depth_m, cam.intrinsics, cam.T_world_camera,
                            frame.body_id == body)
            pts.append(p)
            views.append(np.full(len(p), i, np.int32))
        points, view_index = voxel_downsample(np.concatenate(pts),
                                              PerceptionOptions().voxel_size_m,
                                              np.concatenate(views))
        above = points[:, 2] - world.table.top_z_m >= TABLE_BAND_M
        points, normals, _, _ = object_surface(points[above], view_index[above], centres)
        out.append((points, normals))
    return out


def perceived_segment(world: Any, body: int, segmentation: str,
                      ) -> tuple[np.ndarray, np.ndarray]:
    """The instance perception makes of ``body`` among its neighbours, as a served request
    sees it: the default rig's views go through the product's `perceive` (fusion, table
    removal, instances by ``segmentation``, see `train.CLUTTER_SEGMENTS`), and the instance
    holding most of the body's own rendered points is taken (the renderer's segmentation only
    says which instance is the target: training data). Touching objects can merge into one
    instance and one object can split in two; the ground-truth segment never shows either,
    and the object context a scorer reads moves with them (validation scenes, Euclidean
    instances: 10 % of instances hold < 46 % of one object's points, 10 % are off by > 6 cm
    in centroid). Points [N, 3] and normals [N, 3], world frame; empty when no instance
    covers the body."""
    from scipy.spatial import cKDTree

    from services.perception.core import PerceptionOptions, perceive
    from services.perception.views import decode_views
    from sim_harness.loop import views_from_frames

    frames = rig_frames(world)
    scene = perceive(decode_views(views_from_frames(frames)), None,
                     PerceptionOptions(compute_descriptors=False, segmentation=segmentation))
    own, _ = rendered_clouds(world, [body], frames)[0]
    pts = scene.cloud.points_m
    ids = scene.instance_ids
    empty = np.zeros((0, 3), np.float32)
    if not len(own) or not (ids > 0).any():
        return empty, empty
    near = cKDTree(own).query(pts, distance_upper_bound=PerceptionOptions().voxel_size_m)[0]
    hits = np.bincount(ids[np.isfinite(near) & (ids > 0)], minlength=int(ids.max()) + 1)
    if hits.max() == 0:
        return empty, empty
    on = ids == int(hits.argmax())
    return np.asarray(pts[on]), np.asarray(scene.cloud.normals[on])


def write_shard(path: Path, records: list[dict[str, Any]]) -> None:
    """A shard appears whole or not at all: written beside ``path``, then renamed."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text("".join(json.dumps(r) + "\n" for r in records))
    tmp.rename(path)


def add_neighbours(world: Any, neighbours: list[dict[str, Any]]) -> list[int]:
    """A clutter trial's recorded neighbours (`TrialRecord.neighbours`) placed in ``world``
    at their poses -> their body ids."""
    from sim_harness.objects import ObjectSpec
    from sim_harness.splits import object_split

    return [world.add_object(ObjectSpec(nb["kind"], nb["seed"],
                                        object_split(nb["kind"], nb["seed"])),
                             nb["position_m"], nb["orientation_xyzw"]) for nb in neighbours]


def antipodal_candidates(hand: Any, points_m: np.ndarray, normals: np.ndarray,
                         table_z_m: float | None = None,
                         scene_cloud_m: np.ndarray | None = None) -> tuple[Any, Any]:
    """Antipodal CGRs sampled on an object cloud and the mapper's candidates for ``hand``,
    collision-checked against ``scene_cloud_m`` (default: the object cloud) (``(cgrs, None)``
    when the cloud has no antipodal pair)."""
    from services.mapper.core import CGRs, map_grasps
    from services.perception.cgr import sample_antipodal_cgrs

    pts = np.asarray(points_m, np.float32)
    cg = sample_antipodal_cgrs(pts, np.asarray(normals, np.float32), np.ones(len(pts), np.int32))
    if not len(cg):
        return cg, None
    return cg, map_grasps(CGRs(cg.contact_points_m, cg.approaches, cg.baselines, cg.widths_m,
                               cg.probabilities), hand,
                          scene_cloud_m=np.asarray(points_m if scene_cloud_m is None
                                                   else scene_cloud_m),
                          table=table_z_m)


CANDIDATE_CLOUDS = ("rendered", "mesh")
SCENE_KINDS = ("single", "clutter")
# Clutter levels of the "clutter" trials, as the clutter benchmark's (DexGraspNet 2.0 splits).
CLUTTER_TRIAL_LEVELS = ("dense", "random", "loose")


def parse_objects(text: str) -> list[tuple[str, int]]:
    """The objects of a ``--objects`` value: entries ``kind:seed`` or ``kind:first-last``
    (inclusive), separated by commas or whitespace; ``@path`` reads them from a file (where
    ``#`` starts a comment). Order is kept (shard s takes entry s) and repeats are refused,
    since each object is one shard."""
    from sim_harness.objects import KINDS

    if text.startswith("@"):
        path = Path(text[1:])
        if not path.is_file():
            raise ValueError(f"objects: no file {path}")
        text = "\n".join(line.partition("#")[0] for line in path.read_text().splitlines())
    objects: list[tuple[str, int]] = []
    for entry in text.replace(",", " ").split():
        kind, sep, seeds = entry.partition(":")
        first, dash, last = seeds.partition("-")
        if not sep or not first.isdigit() or (dash and not last.isdigit()):
            raise ValueError(f"objects: {entry!r} is not kind:seed or kind:first-last")
        if kind not in KINDS:
            raise ValueError(f"objects: unknown kind {kind!r} in {entry!r}; expected one of "
                             f"{', '.join(KINDS)}")
        stop = int(last) if dash else int(first)
        if stop < int(first):
            raise ValueError(f"objects: {entry!r} runs backwards")
        objects += [(kind, s) for s in range(int(first), stop + 1)]
    if not objects:
        raise ValueError("objects: no object given")
    twice = [o for o, n in collections.Counter(objects).items() if n > 1]
    if twice:
        raise ValueError(f"objects: {twice[0][0]}:{twice[0][1]} is listed twice")
    return objects


def check_objects(objects: list[tuple[str, int]], split: str) -> None:
    """Refuse (SplitError naming it) any listed object that ``split`` does not own."""
    from sim_harness.objects import ObjectSpec

    for kind, seed in objects:
        ObjectSpec(kind, seed, split)


def run_shard(hand_name: str, shard: int, per_shard: int, seed: int,
              split: str = "train", candidates_from: str = "rendered",
              scenes: str = "single", obj: tuple[str, int] | None = None,
              ) -> list[dict[str, Any]]:
    """All trials of one shard; a pure function of its arguments (reproducible).

    ``candidates_from="rendered"`` plans the candidates on what the camera rig sees of the
    object, as the product plans them on a perceived cloud, so the trials sample the grasps
    the scorer has to judge in service (fingers reaching the unseen sides included);
    ``"mesh"`` plans them on the complete ground-truth surface. ``scenes="single"``: one
    object dropped alone on the table; ``"clutter"``: a generated scene of the split at a
    random clutter level, one of its objects the target, the others hiding part of it from
    the cameras, in the mapper's collision cloud and in the hand's way during the trial.
    ``obj``: the shard's object as (kind, seed), instead of one drawn at random from the
    split (single scenes only; an object of another split is refused)."""
    if candidates_from not in CANDIDATE_CLOUDS:
        raise ValueError(f"candidates_from '{candidates_from}': expected one of "
                         f"{', '.join(CANDIDATE_CLOUDS)}")
    if scenes not in SCENE_KINDS:
        raise ValueError(f"scenes '{scenes}': expected one of {', '.join(SCENE_KINDS)}")
    if scenes == "clutter" and candidates_from != "rendered":
        raise ValueError("clutter trials plan on the rendered cloud (candidates_from='rendered')")
    if scenes == "clutter" and obj is not None:
        raise ValueError("a clutter shard's objects come from its generated scene, not obj")
    from services.hands.registry import load_hand
    from sim_harness.execution import HandAsset
    from sim_harness.objects import ObjectSpec, objects_for_split
    from sim_harness.world import World

    rng = np.random.default_rng([seed, shard, zlib.crc32(split.encode())]
                                + ([zlib.crc32(b"clutter")] if scenes == "clutter" else []))
    hand = load_hand(hand_name)
    asset = HandAsset(hand.name, hand.urdf_text, list(hand.spec.couplings))
    if scenes == "clutter":
        return _clutter_shard(hand, asset, per_shard, rng, split)
    # either way an object of another split is refused
    spec = objects_for_split(split, rng, 1)[0] if obj is None else ObjectSpec(*obj, split)
    with World(seed=int(rng.integers(1 << 31))) as world:
        yaw = rng.uniform(0, 2 * np.pi)
        body = world.add_object(spec, (0.0, 0.0, 0.15),
                                (0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)))
        world.settle()
        mesh_seed = int(rng.integers(1 << 31))  # drawn either way: the rest of rng stays put
        if candidates_from == "rendered":
            pts, nrm = rendered_object_cloud(world, body)
        else:
            mesh, _ = world.object_mesh_world(body)
            pts, faces = mesh.sample(4000, return_index=True, seed=mesh_seed)
            nrm = mesh.face_normals[faces]
        return _run_trials(world, hand, asset, body, pts, nrm, None, per_shard, rng,
                           candidates_from, "")


def _clutter_shard(hand: Any, asset: Any, per_shard: int, rng: np.random.Generator,
                   split: str) -> list[dict[str, Any]]:
    from sim_harness.scenes import SceneGenerator
    from sim_harness.splits import HELDOUT_SCENE_SEED_MIN

    level = str(rng.choice(CLUTTER_TRIAL_LEVELS))
    # held-out scene seeds (>= 1,000,000) are never drawn; the scene generator checks too
    scene_seed = int(rng.integers(HELDOUT_SCENE_SEED_MIN))
    try:
        _, world = SceneGenerator(split).build(level, scene_seed)
    except RuntimeError:  # too many objects rolled off the table: no scene, no trials
        return []
    with world:
        bodies = list(world.object_ids)
        target = bodies[int(rng.integers(len(bodies)))]
        clouds = rendered_clouds(world, bodies)
        pts, nrm = clouds[bodies.index(target)]
        scene_cloud = np.concatenate([c[0] for c in clouds])
        return _run_trials(world, hand, asset, target, pts, nrm, scene_cloud, per_shard, rng,
                           "rendered", level)


def _run_trials(world: Any, hand: Any, asset: Any, body: int, pts: np.ndarray,
                nrm: np.ndarray, scene_cloud: np.ndarray | None, per_shard: int,
                rng: np.random.Generator, candidates_from: str,
                level: str) -> list[dict[str, Any]]:
    """Candidates planned on (pts, nrm) of ``body``; up to ``per_shard`` of them, balanced
    across types, run the perturbation protocol, every object back at its settled pose
    before each trial."""
    from sim_harness.execution import GraspCommand
    from sim_harness.trials import PROTOCOL, perturbation_trial

    records: list[dict[str, Any]] = []
    if len(pts) < 8:
        return records
    poses = world.poses()
    others = [b for b in world.object_ids if b != body]
    neighbours = [{"kind": world.objects[b].spec.kind, "seed": int(world.objects[b].spec.seed),
                   "position_m": list(map(float, poses[b].position_m)),
                   "orientation_xyzw": list(map(float, poses[b].orientation_xyzw))}
                  for b in others]
    spec, pose = world.objects[body].spec, poses[body]
    cg, mapped = antipodal_candidates(hand, pts, nrm, world.table.top_z_m, scene_cloud)
    if mapped is None:
        return records
    for k in balanced_order(mapped.grasp_type_index, len(hand.grasp_type_names), per_shard,
                            rng):
        for b, ps in poses.items():
            world.set_pose(b, ps.position_m, ps.orientation_xyzw)
        command = GraspCommand(mapped.grasp_type_names[mapped.grasp_type_index[k]],
                               hand.joint_names, mapped.q_full[k], mapped.q_preshape[k],
                               mapped.T_world_base[k], mapped.T_world_pregrasp[k])
        out = perturbation_trial(world.client_id, asset, command, body,
                                 [world.table_id, world.plane_id, *others])
        records.append(asdict(TrialRecord(
            hand.name, spec.kind, spec.seed, list(map(float, pose.position_m)),
            list(map(float, pose.orientation_xyzw)), command.grasp_type,
            float(cg.widths_m[mapped.cgr_index[k]]), float(mapped.depth_m[k]),
            mapped.T_world_base[k].tolist(), mapped.q_full[k].tolist(),
            mapped.q_preshape[k].tolist(), out.label, out.translation_m,
            out.rotation_deg, float(cg.probabilities[mapped.cgr_index[k]]), int(k),
            candidates_from, neighbours, level, PROTOCOL, out.rise_m)))
    return records


def replay_object(records: list[dict[str, Any]], jitter_m: float = 0.0,
                  jitter_deg: float = 0.0, seed: int = 0) -> list[int]:
    """Labels of the trials of one recorded object run again with the current protocol, in
    a fresh world, the hand base moved by ``jitter_m`` (m) and turned by ``jitter_deg`` in a
    random direction (0: an exact replay). How often they agree with the recorded labels
    bounds the accuracy any scorer can reach on these labels."""
    return [o.label for o in replay_outcomes(records, jitter_m, jitter_deg, seed)]


def jittered_bases(records: list[dict[str, Any]], jitter_m: float = 0.0,
                   jitter_deg: float = 0.0, seed: int = 0) -> np.ndarray:
    """T_world_base [N, 4, 4] of one recorded object's trials, each hand base turned by
    ``jitter_deg`` about its own origin and then moved by ``jitter_m`` (m), in random
    directions drawn from ``seed`` and the object: the poses `replay_outcomes` runs, so a
    model can be scored at exactly the poses a replay labelled."""
    from sim_harness.transforms import random_unit_vectors, turn_and_shift

    r0 = records[0]
    rng = np.random.default_rng([seed, r0["object_seed"], zlib.crc32(r0["object_kind"].encode())])
    direction = random_unit_vectors(rng, (len(records), 2))  # per trial: turn axis, shift
    T = np.array([r["T_world_base"] for r in records], dtype=np.float64).reshape(-1, 4, 4)
    return turn_and_shift(T, direction[:, 0], direction[:, 1], jitter_deg, jitter_m)


def replay_outcomes(records: list[dict[str, Any]], jitter_m: float = 0.0,
                    jitter_deg: float = 0.0, seed: int = 0,
                    options: ExecutionOptions | None = None) -> list[Any]:
    """`replay_object`'s trial outcomes (`sim_harness.trials.TrialOutcome`), the recorded
    neighbours of a clutter trial standing at their poses. ``options``: the executor's
    (its time step the world's too); None = the protocol's."""
    from services.hands.registry import load_hand
    from services.mapper.core import MapperOptions
    from services.scorer.hoi import grasp_frames
    from sim_harness.execution import ExecutionOptions, GraspCommand, HandAsset
    from sim_harness.objects import ObjectSpec
    from sim_harness.splits import object_split
    from sim_harness.trials import perturbation_trial
    from sim_harness.world import World

    r0 = records[0]
    kind, obj_seed = r0["object_kind"], r0["object_seed"]
    hand = load_hand(r0["hand"])
    asset = HandAsset(hand.name, hand.urdf_text, list(hand.spec.couplings))
    T_world_base = jittered_bases(records, jitter_m, jitter_deg, seed)
    # Records keep no pregrasp: the mapper's is the grasp moved back along the CGR's approach,
    # the z axis of the grasp's contact frame (PCF).
    T_base_pcf = grasp_frames(hand, [r["grasp_type"] for r in records],
                              np.array([r["width_m"] for r in records]))
    pregrasp_offset_m = MapperOptions().pregrasp_offset_m
    outcomes = []
    opts = options or ExecutionOptions()
    with World(seed=seed, time_step_s=opts.time_step_s) as world:
        body = world.add_object(ObjectSpec(kind, obj_seed, object_split(kind, obj_seed)),
                                r0["object_position_m"], r0["object_orientation_xyzw"])
        others = add_neighbours(world, r0.get("neighbours", []))
        for r, T_bp, T_jit in zip(records, T_base_pcf, T_world_base, strict=True):
            world.set_pose(body, r["object_position_m"], r["object_orientation_xyzw"])
            for b, nb in zip(others, r0.get("neighbours", []), strict=True):
                world.set_pose(b, nb["position_m"], nb["orientation_xyzw"])
            T_pre = T_jit.copy()
            T_pre[:3, 3] -= pregrasp_offset_m * (T_jit[:3, :3] @ T_bp[:3, 2])
            command = GraspCommand(r["grasp_type"], hand.joint_names, np.array(r["q_full"]),
                                   np.array(r["q_preshape"]), T_jit, T_pre)
            outcomes.append(perturbation_trial(world.client_id, asset, command, body,
                                               [world.table_id, world.plane_id, *others],
                                               opts))
    return outcomes


def relabel_shard(src: Path, dst: Path) -> tuple[int, int]:
    """The trials of shard ``src`` run again with the current protocol, each record's label,
    translation, rotation, rise and protocol replaced, written atomically to ``dst``
    -> (trials, labels that changed)."""
    from services.scorer.train import read_shards, record_groups
    from sim_harness.trials import PROTOCOL

    records = read_shards([src])
    changed = 0
    for idx in record_groups(records).values():
        for i, o in zip(idx, replay_outcomes([records[i] for i in idx]), strict=True):
            changed += int(records[i]["label"] != o.label)
            records[i].update(label=int(o.label), translation_m=o.translation_m,
                              rotation_deg=o.rotation_deg, rise_m=o.rise_m, protocol=PROTOCOL)
    write_shard(dst, records)
    return len(records), changed


def relabel(src_root: Path, dst_root: Path, workers: int = 2) -> dict[str, Any]:
    """Every shard under ``src_root`` relabelled into the same path under ``dst_root``;
    shards already there are skipped (resumable); progress on stderr."""
    from concurrent.futures import ProcessPoolExecutor

    # shard-major order, as gen-data: an interrupted run leaves every hand about as far along
    shards = sorted(src_root.glob("*/shard_*.jsonl"), key=lambda s: (s.name, s.parent.name))
    todo = [(s, d) for s in shards if not (d := dst_root / s.relative_to(src_root)).exists()]
    t0, trials, changed = time.monotonic(), 0, 0
    with ProcessPoolExecutor(max(1, workers)) as pool:
        for n, (t, c) in enumerate(pool.map(relabel_shard, *zip(*todo, strict=True))
                                   if todo else []):
            trials, changed = trials + t, changed + c
            print(f"\r  shards {n + 1}/{len(todo)}  trials {trials}  labels changed "
                  f"{changed / max(trials, 1):5.1%}  {trials / (time.monotonic() - t0):5.2f} "
                  "trials/s", end="", file=sys.stderr, flush=True)
    if todo:
        print(file=sys.stderr)
    return {"shards": len(todo), "trials": trials, "labels_changed": changed,
            "seconds": time.monotonic() - t0}


def accuracy_ceiling(agreement: float) -> float:
    """Upper bound on any predictor's accuracy against labels that agree with an
    indistinguishable replay a fraction ``agreement`` of the time: with p the chance a grasp
    holds, agreement = E[p^2 + (1-p)^2] and the best accuracy E[max(p, 1-p)]
    = E[(1 + |2p-1|) / 2] <= (1 + sqrt(E[(2p-1)^2])) / 2 = (1 + sqrt(2a - 1)) / 2."""
    return float((1 + np.sqrt(max(2 * agreement - 1, 0.0))) / 2)


def label_agreement(root: Path, jitters: list[tuple[float, float]], workers: int = 2,
                    ) -> list[dict[str, Any]]:
    """Every recorded trial under ``root`` replayed once per (jitter_m, jitter_deg): per hand,
    the fraction of replays that give the recorded label (`replay_object`)."""
    from concurrent.futures import ProcessPoolExecutor

    from services.scorer.train import load_records, record_groups

    records = load_records(root)
    groups = record_groups(records).values()
    jobs = [[records[i] for i in idx] for idx in groups]
    rows = []
    with ProcessPoolExecutor(workers) as pool:
        for jitter_m, jitter_deg in jitters:
            agree: dict[str, list[int]] = {}
            t0 = time.monotonic()
            for n, (job, labels) in enumerate(zip(jobs, pool.map(
                    replay_object, jobs, [jitter_m] * len(jobs), [jitter_deg] * len(jobs)),
                    strict=True)):
                agree.setdefault(job[0]["hand"], []).extend(
                    int(a == r["label"]) for a, r in zip(labels, job, strict=True))
                print(f"\r  jitter {jitter_m * 1000:g} mm / {jitter_deg:g} deg  objects "
                      f"{n + 1}/{len(jobs)}  {time.monotonic() - t0:5.0f} s", end="",
                      file=sys.stderr, flush=True)
            print(file=sys.stderr)
            rows += [{"hand": h, "split": root.name, "jitter_m": jitter_m,
                      "jitter_deg": jitter_deg, "trials": len(a),
                      "agreement": float(np.mean(a)),
                      "accuracy_ceiling": accuracy_ceiling(float(np.mean(a)))}
                     for h, a in sorted(agree.items())]
    return rows


def gen_data(out_dir: Path, hands: list[str], trials: int, per_shard: int, workers: int,
             address: str | None, seed: int = 0, split: str = "train",
             candidates_from: str = "rendered", scenes: str = "single",
             objects: list[tuple[str, int]] | None = None) -> dict[str, Any]:
    """Run the shards of ``trials`` trials per hand on Ray; returns throughput figures.
    ``objects``: one shard per listed object, in order, instead (``trials`` is then
    ignored); a resumed run must list the same objects."""
    import ray

    if objects is not None:
        if scenes != "single":
            raise ValueError("objects: only single-object scenes take listed objects")
        check_objects(objects, split)  # before any trial runs
    if address:  # a running cluster: it must answer, and run trials as this machine would
        from services.scorer.cluster import check_nodes, connect

        connect(address)
        try:
            nodes = check_nodes(hands)
        except Exception:
            ray.shutdown()
            raise
        print(f"  Ray cluster at {address}: {nodes} node(s) hold this commit's trial code",
              file=sys.stderr)
    else:
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                 ignore_reinit_error=True)
    remote = ray.remote(num_cpus=1)(run_shard)
    shards_per_hand = len(objects) if objects else max(1, -(-trials // per_shard))
    todo = []
    for hand in hands:
        (out_dir / hand).mkdir(parents=True, exist_ok=True)
    # shard-major order: an interrupted run leaves every hand with about as many new trials
    for s in range(shards_per_hand):
        for hand in hands:
            path = out_dir / hand / f"shard_{s:05d}.jsonl"
            if not path.exists():  # resumable: finished shards stay
                todo.append((hand, s, path))
    pending = {remote.remote(h, s, per_shard, seed, split, candidates_from, scenes,
                             objects[s] if objects else None): (h, s, path)
               for h, s, path in todo}
    t0, done_trials, positives, short = time.monotonic(), 0, 0, 0
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        _, _, path = pending.pop(ready[0])
        records = ray.get(ready[0])
        write_shard(path, records)
        done_trials += len(records)
        short += len(records) < per_shard
        positives += sum(r["label"] for r in records)
        rate = done_trials / max(time.monotonic() - t0, 1e-9)
        print(f"\r  shards {len(todo) - len(pending)}/{len(todo)}  trials {done_trials}  "
              f"positive {positives / max(done_trials, 1):5.1%}  {rate:5.2f} trials/s", end="",
              file=sys.stderr, flush=True)
    print(file=sys.stderr)
    ray.shutdown()
    elapsed = time.monotonic() - t0
    if short:  # a shard runs what the mapper finds on its object, up to per_shard
        print(f"  {short} of {len(todo)} shards ran fewer than {per_shard} trials: their "
              "objects gave fewer candidates than that", file=sys.stderr)
    return {"trials": done_trials, "positives": positives, "seconds": elapsed,
            "trials_per_s": done_trials / max(elapsed, 1e-9), "shards": len(todo),
            "short_shards": short}
