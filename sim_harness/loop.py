"""The harness as a robot: render views -> ``POST /v1/grasps`` through the SDK -> execute top-1.

Ground truth only judges the outcome (which body the grasp was on, whether it was lifted).
Any oracle *input* (a ground-truth cloud, ground-truth CGRs) is named in ``oracle`` of every
record and summary that used it.
"""

from __future__ import annotations

import json
import sys
import time
import zlib
from collections import Counter
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from adavlg.client import (
    AdavlgError,
    GatewayUnreachableError,
    GraspClient,
    PlanResult,
    camera_view,
    cgr_array,
)
from sim_harness.cameras import Camera, Frame, closeup_camera, picture_camera, render
from sim_harness.execution import (
    ExecutionOptions,
    ExecutionResult,
    GraspCommand,
    HandAsset,
    LoadedHand,
    execute_grasp,
)
from sim_harness.geometry import point_mesh_distance
from sim_harness.scenes import Scene, generate_scene, load_scene_world
from sim_harness.transforms import random_unit_vectors, turn_and_shift
from sim_harness.world import World

ORACLE_GT_CLOUD = "ground_truth_object_cloud"
ORACLE_GT_CGRS = "ground_truth_cgrs"
FAILURE_CATEGORIES = ("no_candidate", "collision", "slip", "missed_target")


@dataclass
class TrialRecord:
    hand: str
    split: str
    level: str
    scene_seed: int
    mode: str
    outcome: str  # success / no_candidate / initial_collision / dropped / no_contact
    grasp_type: str = ""
    score: float = 0.0
    candidates: int = 0
    target_kind: str = ""
    lift_height_m: float = 0.0
    plan_ms: float = 0.0
    stage_ms: dict[str, float] = field(default_factory=dict)
    oracle: list[str] = field(default_factory=list)
    request_id: str = ""
    image: str = ""
    viewer: str = ""  # the gateway's 3-D page of the plan, written with the picture
    ranking: str = ""  # what ordered the candidates (the gateway's answer)
    scorer_weights: str = ""  # the decision model behind a scorer ranking (name@sha256 prefix)
    # the stack's planning settings (e.g. perception's segmentation), as the bench was told
    settings: dict[str, Any] = field(default_factory=dict)

    @property
    def failure_category(self) -> str:
        return {"no_candidate": "no_candidate", "initial_collision": "collision",
                "dropped": "slip", "no_contact": "missed_target"}.get(self.outcome, "")


def stack_down(exc: AdavlgError) -> bool:
    """The gateway, or a backend it needs, was down: no trial took place. Such an error is
    raised, never recorded as a ``no_candidate`` trial (a resumed run would reuse it)."""
    return isinstance(exc, GatewayUnreachableError) or exc.status in ("UNAVAILABLE", 503)


def views_from_frames(frames: list[Frame]) -> list[Any]:
    return [camera_view(np.where(f.depth_m > 0, f.depth_m, np.nan), f.camera.intrinsics.K,
                        f.camera.T_world_camera, rgb=f.rgb, camera_id=f.camera.name)
            for f in frames]


def target_body(world: World, contact_point_m: np.ndarray) -> int:
    """The object whose ground-truth surface is nearest to the grasp's contact (evaluation)."""
    best, best_d = -1, np.inf
    for body in world.object_ids:
        mesh, _ = world.object_mesh_world(body)
        d = float(point_mesh_distance(contact_point_m[None], mesh)[0])
        if d < best_d:
            best, best_d = body, d
    return best


def oracle_interface(world: World, body: int, spacing_points: int = 3000,
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Ground-truth surface samples and normals of one object (an oracle input)."""
    mesh, _ = world.object_mesh_world(body)
    pts, faces = mesh.sample(spacing_points, return_index=True, seed=0)
    return np.asarray(pts, np.float32), np.asarray(mesh.face_normals[faces], np.float32)


def picture_cameras(frames: list[Frame], contact_m: np.ndarray) -> list[Camera]:
    """What a grasp picture shows, side by side: the first rig camera and the top-down one at
    1.5x their pixels, and a close-up of the grasp's contact from the first camera's side."""
    first, top = frames[0].camera, frames[-1].camera
    return [picture_camera(first, 1.5), picture_camera(top, 1.5),
            closeup_camera(contact_m, first.T_world_camera[:3, 3])]


def render_pictures(world: World, cameras: list[Camera], path: Path) -> None:
    from PIL import Image

    Image.fromarray(np.concatenate([render(world.client_id, c).rgb for c in cameras],
                                   axis=1)).save(path)


def draw_grasp_png(world: World, asset: HandAsset, command: GraspCommand, frames: list[Frame],
                   path: Path, contact_m: np.ndarray | None = None) -> None:
    """The scene with the hand placed at the chosen grasp (`picture_cameras`; without
    ``contact_m`` the close-up looks at the hand's base)."""
    hand = LoadedHand(world.client_id, asset, command, ExecutionOptions())
    try:
        hand.teleport(command.T_world_base)
        hand.set_joints(command.q_grasp)
        render_pictures(world, picture_cameras(
            frames, command.T_world_base[:3, 3] if contact_m is None else contact_m), path)
    finally:
        hand.remove()


def with_arm_error(command: GraspCommand, error_m: float, error_deg: float,
                   rng: np.random.Generator) -> GraspCommand:
    """The command as an arm that misses by exactly ``error_m`` and ``error_deg`` executes
    it: the base turned about a random axis through its origin and moved in a random
    direction, the pre-grasp carried along rigidly, so the approach stays the planned one
    relative to the hand."""
    axis, shift = random_unit_vectors(rng, (2,))
    base = command.T_world_base[None]
    return replace(
        command,
        T_world_base=turn_and_shift(base, axis[None], shift[None], error_deg, error_m)[0],
        T_world_pregrasp=turn_and_shift(command.T_world_pregrasp[None], axis[None], shift[None],
                                        error_deg, error_m, pivot_m=base[:, :3, 3])[0])


def arm_error_rng(hand: str, scene_seed: int) -> np.random.Generator:
    """One draw per (hand, scene): every ranking and model meets the same arm error."""
    return np.random.default_rng([scene_seed, zlib.crc32(hand.encode())])


def run_trial(client: GraspClient, asset: HandAsset, scene: Scene, *, mode: str = "cluttered",
              image_dir: Path | None = None,
              arm_error: tuple[float, float] = (0.0, 0.0)) -> TrialRecord:
    """One top-1 trial. ``arm_error`` (m, deg): the executed pose misses the planned one by
    exactly that much (`with_arm_error`); the picture shows the planned grasp."""
    world = load_scene_world(scene)
    rec = TrialRecord(asset.name, scene.split, scene.level, scene.seed, mode, "no_candidate")
    try:
        frames = [render(world.client_id, c) for c in scene.cameras]
        t0 = time.perf_counter()
        if mode == "cluttered":
            result = client.plan(views_from_frames(frames), asset.name, max_candidates=64)
        elif mode == "oracle_interface":
            # Oracle: ground-truth cloud of the object nearest the workspace centre, CGRs from
            # the product sampler run on it. Flagged in every output.
            rec.oracle = [ORACLE_GT_CLOUD, ORACLE_GT_CGRS]
            result = _oracle_plan(client, world, asset.name)
        else:
            raise ValueError(f"unknown mode {mode}")
        rec.plan_ms = (time.perf_counter() - t0) * 1000
        rec.stage_ms = result.stage_ms
        rec.request_id = result.request_id
        rec.candidates = len(result)
        if image_dir is not None:  # every trial, an empty plan too: it shows why
            rec.viewer, _ = save_viewer_page(
                client, result.request_id,
                image_dir / f"{asset.name}_{scene.level}_{scene.seed}_plan.html")
        if not len(result):
            return rec
        rec.ranking = result.ranking  # an empty answer ranked nothing
        g = result.grasps[0]
        command = GraspCommand.from_proto(g)
        rec.grasp_type, rec.score = g.grasp_type, float(g.score)
        contact = np.array([g.source.contact_point_m.x, g.source.contact_point_m.y,
                            g.source.contact_point_m.z])
        body = target_body(world, contact)
        rec.target_kind = world.objects[body].spec.kind
        if image_dir is not None:
            image_dir.mkdir(parents=True, exist_ok=True)
            path = image_dir / f"{asset.name}_{scene.level}_{scene.seed}.png"
            draw_grasp_png(world, asset, command, frames, path, contact)
            rec.image = str(path)
        obstacles = [world.table_id, world.plane_id, *(b for b in world.object_ids if b != body)]
        if any(arm_error):
            command = with_arm_error(command, *arm_error, arm_error_rng(asset.name, scene.seed))
        outcome: ExecutionResult = execute_grasp(world.client_id, asset, command, body, obstacles)
        rec.outcome, rec.lift_height_m = outcome.outcome, outcome.lift_height_m
        return rec
    finally:
        world.close()


def save_viewer_page(client: GraspClient, request_id: str, path: Path) -> tuple[str, str]:
    """(the gateway's 3-D page of a plan written to ``path``, "") or ("", why there is none,
    e.g. the gateway keeps no plans): a trial or the demo never fails for want of a page."""
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        return str(client.save_viewer(request_id, path)), ""
    except AdavlgError as exc:
        if stack_down(exc):
            raise
        return "", str(exc)


def _oracle_plan(client: GraspClient, world: World, hand: str) -> PlanResult:
    from services.perception.cgr import sample_antipodal_cgrs

    centre = np.array([0.0, 0.0])
    body = min(world.object_ids,
               key=lambda b: float(np.linalg.norm(world.pose(b).position_m[:2] - centre)))
    pts, nrm = oracle_interface(world, body)
    cg = sample_antipodal_cgrs(pts, nrm, np.ones(len(pts), np.int32))
    scene_pts = np.concatenate([oracle_interface(world, b)[0] for b in world.object_ids])
    return client.plan_interface(
        hand, pts, cgr_array(cg.contact_points_m, cg.approaches, cg.baselines, cg.widths_m,
                             cg.probabilities),
        object_normals=nrm, scene_points_m=scene_pts, table_z_m=world.table.top_z_m,
        max_candidates=64)


def summarise(records: list[TrialRecord]) -> dict[str, Any]:
    n = len(records)
    wins = sum(r.outcome == "success" for r in records)
    failures = Counter(r.failure_category for r in records if r.outcome != "success")
    first = records[0] if records else None
    return {
        "hand": first.hand if first else "", "level": first.level if first else "",
        "split": first.split if first else "", "mode": first.mode if first else "",
        "scenes": len({r.scene_seed for r in records}), "trials": n,
        "success_rate": wins / n if n else 0.0,
        "failures": {c: failures.get(c, 0) for c in FAILURE_CATEGORIES},
        "oracle": sorted({o for r in records for o in r.oracle}),
        # Trials without candidates report no ranking; the rest name theirs.
        "ranking": ",".join(sorted({r.ranking for r in records if r.ranking})),
        "plan_ms_p50": float(np.median([r.plan_ms for r in records])) if n else 0.0,
    }


# The stack's planning settings before trial records kept them (the defaults of the time).
LEGACY_SETTINGS: dict[str, Any] = {"robust_top": 0, "table_skim": "off",
                                   "segmentation": "euclidean", "arm_error_m_deg": [0.0, 0.0]}


def append_record(path: Path, record: Any) -> None:
    """One trial record (a dataclass) as a JSON line: a killed run resumes from the file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as f:
        f.write(json.dumps(asdict(record)) + "\n")


def run_clutter_bench(client: GraspClient, hand: str, split: str, level: str, scenes: int,
                      seed: int, mode: str = "cluttered", image_dir: Path | None = None,
                      records_path: Path | None = None, ranking: str | None = None,
                      scorer_weights: str = "", settings: dict[str, Any] | None = None,
                      ) -> tuple[dict[str, Any], list[TrialRecord]]:
    """``scenes`` scenes with seeds seed, seed+1, ...; one top-1 trial each; progress on stderr.

    Records are appended to ``records_path`` as JSON lines and reused when the run resumes
    (only those made with the same ``ranking``, when given, the same ``scorer_weights`` and
    the same ``settings``: a retrained model's or a differently set stack's trials are new
    trials; records from before settings were kept count as `LEGACY_SETTINGS`).
    """
    settings = {**LEGACY_SETTINGS, **(settings or {})}
    asset = HandAsset.from_api(client.get_hand(hand))
    done: dict[int, TrialRecord] = {}
    if records_path is not None and records_path.exists():
        for line in records_path.read_text().splitlines():
            r = json.loads(line)
            # Records from before the field existed were all ranked by the type prior.
            r.setdefault("ranking", "cgr_type_prior")
            if (r["hand"], r["split"], r["level"], r["mode"]) == (hand, split, level, mode) \
                    and ranking in (None, r["ranking"]) \
                    and r.get("scorer_weights", "") == scorer_weights \
                    and {**LEGACY_SETTINGS, **r.get("settings", {})} == settings:
                done[r["scene_seed"]] = TrialRecord(**r)
    records: list[TrialRecord] = []
    t0 = time.monotonic()
    for i in range(scenes):
        s = seed + i
        rec = done.get(s)
        if rec is None:
            scene = generate_scene(split, level, s)
            try:
                rec = run_trial(client, asset, scene, mode=mode, image_dir=image_dir,
                                arm_error=tuple(settings["arm_error_m_deg"]))
            except AdavlgError as exc:
                if stack_down(exc):
                    print(file=sys.stderr)  # end the progress line before the error
                    raise
                rec = TrialRecord(hand, split, level, s, mode, "no_candidate",
                                  request_id=exc.request_id)
            rec.scorer_weights = scorer_weights
            rec.settings = settings
            if records_path is not None:
                append_record(records_path, rec)
        records.append(rec)
        wins = sum(r.outcome == "success" for r in records)
        print(f"\r  {hand:<9} {level:<7} {i + 1:>3}/{scenes}  success {wins / len(records):6.1%}"
              f"  last {rec.outcome:<17} {time.monotonic() - t0:6.0f} s", end="",
              file=sys.stderr, flush=True)
    print(file=sys.stderr)
    return summarise(records), records


def table_markdown(rows: list[dict[str, Any]], title: str) -> str:
    hands = sorted({r["hand"] for r in rows})
    levels = [lv for lv in ("dense", "random", "loose") if any(r["level"] == lv for r in rows)]
    by = {(r["hand"], r["level"]): r for r in rows}
    lines = [f"### {title}", "", "| hand | " + " | ".join(levels) + " | mean |",
             "|---|" + "---|" * (len(levels) + 1)]
    for h in hands:
        vals = [by[(h, lv)]["success_rate"] for lv in levels if (h, lv) in by]
        cells = [f"{by[(h, lv)]['success_rate']:.1%} ({by[(h, lv)]['trials']})"
                 if (h, lv) in by else "–" for lv in levels]
        lines.append(f"| {h} | " + " | ".join(cells) + f" | {np.mean(vals):.1%} |")
    fails = Counter()
    for r in rows:
        fails.update(r["failures"])
    lines += ["", "Failures: " + ", ".join(f"{k} {fails.get(k, 0)}" for k in FAILURE_CATEGORIES),
              ""]
    return "\n".join(lines)



def wilson_interval(successes: float, trials: int) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate (honest at 0 % and 100 % too)."""
    if trials == 0:
        return 0.0, 1.0
    from scipy.stats import binomtest

    ci = binomtest(round(successes), trials).proportion_ci(0.95, method="wilson")
    return float(ci.low), float(ci.high)


def plot_clutter(groups: list[tuple[str, list[dict[str, Any]]]], path: Path) -> None:
    """Grouped bars: top-1 success per hand (all levels pooled) and overall, one bar per
    labelled group of rows, with 95 % Wilson intervals and the trial counts."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    hands = sorted({r["hand"] for _, rows in groups for r in rows})
    columns = [*hands, "all hands"]
    fig, ax = plt.subplots(figsize=(2.2 * len(columns) + 2, 4.6))
    width = 0.8 / max(len(groups), 1)
    for g, (label, rows) in enumerate(groups):
        rates, lows, highs, counts = [], [], [], []
        for col in columns:
            sel = [r for r in rows if col in (r["hand"], "all hands")]
            trials = sum(r["trials"] for r in sel)
            wins = sum(r["success_rate"] * r["trials"] for r in sel)
            rate = wins / trials if trials else np.nan
            lo, hi = wilson_interval(wins, trials)
            rates.append(rate)
            lows.append(rate - lo if trials else 0.0)
            highs.append(hi - rate if trials else 0.0)
            counts.append(trials)
        x = np.arange(len(columns)) + (g - (len(groups) - 1) / 2) * width
        bars = ax.bar(x, rates, width, yerr=[lows, highs], capsize=3, label=label)
        for bar, rate, high, n in zip(bars, rates, highs, counts, strict=True):
            if n:  # above the interval, so the two never overlap
                ax.annotate(f"{rate:.0%}\n({n})",
                            (bar.get_x() + bar.get_width() / 2, rate + high),
                            xytext=(0, 2), textcoords="offset points", ha="center",
                            va="bottom", fontsize=7)
    ax.set_xticks(np.arange(len(columns)), columns)
    ax.set_ylim(0, 1.25)
    ax.set_ylabel("top-1 success (95 % Wilson interval)")
    ax.set_title("Clutter grasping, all levels pooled (trials)")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=1)
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
