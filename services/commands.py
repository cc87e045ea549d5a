"""Sub-commands of `adavlg` beyond the runtime ones: hands, plans, bench, demo."""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

DEFAULT_WEIGHTS = "data/scorer/models/decision_model.pt"  # the joint model the scorer serves
# Trial records of the current labelling protocol (perturbation/2), one <split>/ per split.
# data/scorer/<split> keeps the perturbation/1 trials they were relabelled from.
TRIALS_ROOT = "data/scorer/v2"

def cmd_demo(args: argparse.Namespace) -> int:
    from services.demo import run_demo

    return run_demo(out_dir=args.out, timeout_s=args.timeout)


def cmd_plans(args: argparse.Namespace) -> int:
    """The gateway's kept plans: a table of the newest, one plan's 3-D viewer page, or one
    plan replayed against the stack as it is now."""
    from adavlg.client import AdavlgError, GraspClient
    from adavlg.codecs import plan_file_stem
    from services.runtime.config import gateway_http_url, service_addr

    try:
        with GraspClient(gateway_http_url(), service_addr("gateway"), timeout_s=60) as client:
            if args.request_id is None:
                kept = client.recent_plans(args.limit)
                if not kept:
                    print("no kept plans (the history is empty or off: ADAVLG_GATEWAY_HISTORY)")
                for k in kept:
                    print(f"{k['planned_at'][:19]}  {k['request_id']:<34} {k['hand']:<10} "
                          f"{k['mode']:<10} {k['grasps']:>3} grasps  "
                          f"{k['size_bytes'] / 1e6:6.2f} MB")
                return 0
            plan = client.get_plan(args.request_id)
            if args.replay:
                fresh = client.plan_request(client.get_plan_request(args.request_id))
                print("\n".join(compare_plans(plan, fresh, args.top)))
                plan = fresh  # the viewer below shows the new plan
            out = Path(args.out or f"{plan_file_stem(plan.request_id)}.html")
            client.save_viewer(plan.request_id, out, top=args.top)
    except (AdavlgError, ValueError, OSError) as exc:
        print(f"adavlg plans: {exc}", file=sys.stderr)
        return 1
    best = (f"best {plan.grasp_types[0]} score {plan.scores[0]:.2f}" if len(plan)
            else f"no grasps ({plan.empty_reason})")
    print(f"{plan.request_id}: {plan.hand}, {len(plan)} grasps, ranking {plan.ranking}, {best}")
    print(f"viewer: {out}")
    return 0


def compare_plans(then: Any, now: Any, top: int = 5) -> list[str]:
    """Lines comparing a kept plan with the same request planned again (``PlanResult``s):
    the models, the best ``top`` grasps side by side, and how far the best one moved."""
    import numpy as np

    lines = [f"replayed {then.request_id} as {now.request_id} ({then.hand})",
             f"  scorer model: {then.scorer_model_version or 'none'} -> "
             f"{now.scorer_model_version or 'none'}; ranking {then.ranking} -> {now.ranking}",
             f"  {'rank':<5} {'then':<28} {'now':<28}"]
    for i in range(min(top, max(len(then), len(now)))):
        cells = [f"{p.grasp_types[i]} {p.scores[i]:.2f}" if i < len(p) else "-"
                 for p in (then, now)]
        lines.append(f"  {i + 1:<5} {cells[0]:<28} {cells[1]:<28}")
    if len(then) and len(now):
        A, B = then.T_world_base[0], now.T_world_base[0]
        cos = np.clip((np.trace(A[:3, :3].T @ B[:3, :3]) - 1) / 2, -1.0, 1.0)
        moved_mm = float(np.linalg.norm(A[:3, 3] - B[:3, 3]) * 1000)
        same = then.grasp_types[0] == now.grasp_types[0] and moved_mm < 1.0
        lines.append(f"  best grasp: {'unchanged' if same else 'changed'} (moved "
                     f"{moved_mm:.1f} mm, turned {np.degrees(np.arccos(cos)):.1f} deg)")
    else:
        lines.append(f"  grasps: {len(then)} then, {len(now)} now"
                     + (f" ({now.empty_reason})" if not len(now) else ""))
    return lines


def cmd_hands(args: argparse.Namespace) -> int:
    from services.hands.__main__ import build_cli

    argv = [args.hands_command]
    if args.hands_command == "build":
        argv += args.names
    elif args.hands_command == "add":
        argv += [args.urdf, args.spec] + (["--overwrite"] if args.overwrite else [])
    return build_cli(argv)


def run_provenance() -> dict[str, Any]:
    """Commit, machine and the ADAVLG_* settings in force, recorded with every benchmark
    result (a setting such as ADAVLG_GATEWAY_HISTORY= changes what a run measures)."""
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                                check=True).stdout.strip()
        dirty = bool(subprocess.run(["git", "status", "--porcelain"], capture_output=True,
                                    text=True).stdout.strip())
    except (OSError, subprocess.CalledProcessError):
        commit, dirty = "unknown", False
    return {"commit": commit + ("-dirty" if dirty else ""), "machine": platform.machine(),
            "processor": platform.processor() or platform.machine(),
            "cpus": str(os.cpu_count()), "python": platform.python_version(),
            "environment": {k: v for k, v in sorted(os.environ.items())
                            if k.startswith("ADAVLG_")}}


def known_hands_or_exit(flag: str, names: list[str]) -> None:
    """One line naming ``flag`` unless every name is a registered hand."""
    from services.hands.registry import list_hands

    known = list_hands()
    unknown = [h for h in names if h not in known]
    if unknown:
        raise SystemExit(f"{flag}: unknown hand(s) {', '.join(unknown)}; known: "
                         f"{', '.join(known)}")


def counts_or_exit(counts: tuple[tuple[str, int | None], ...]) -> None:
    """One line naming the first (flag, value) whose value is below 1 (None: not given)."""
    for flag, value in counts:
        if value is not None and value < 1:
            raise SystemExit(f"{flag} must be at least 1, not {value}")


def check_bench_flags(args: argparse.Namespace) -> None:
    """One line naming the flag, before any stack starts or file is written, for a hand,
    level or count a benchmark cannot run (an empty table with exit 0, or a traceback
    minutes in, is what they gave)."""
    from sim_harness.scenes import CLUTTER_LEVELS

    for flag, value in (("--hand", args.hand), ("--hands", args.hands)):
        known_hands_or_exit(flag, [h for h in (value or "").split(",") if h])
    unknown = [lv for lv in (args.level or "").split(",") if lv and lv not in CLUTTER_LEVELS]
    if unknown:
        raise SystemExit(f"--level: unknown level(s) {', '.join(unknown)}; known: "
                         f"{', '.join(CLUTTER_LEVELS)}")
    counts_or_exit((("--scenes", args.scenes), ("--repeats", args.repeats)))
    _in_range_or_exit(args, {"arm-error-mm": (0.0, 50.0), "arm-error-deg": (0.0, 30.0)})
    if args.bench_name in ("clutter", "language", "tracking", "dynamic"):
        scene_seeds_or_exit(args.split or "heldout", args.seed, args.scenes or 1)


def scene_seeds_or_exit(split: str, seed: int, scenes: int) -> None:
    """Every scene seed of a run (seed .. seed + scenes - 1) must belong to its split."""
    from sim_harness.splits import HELDOUT_SCENE_SEED_MIN, scene_seed_split_ok

    bad = next((s for s in (seed, seed + scenes - 1) if not scene_seed_split_ok(split, s)), None)
    if bad is not None:
        rule = (f">= {HELDOUT_SCENE_SEED_MIN:,}" if split == "heldout"
                else f"below {HELDOUT_SCENE_SEED_MIN:,} (e.g. --seed 0)")
        raise SystemExit(f"--seed: scene seed {bad:,} is not a {split} scene seed; {split} "
                         f"scenes use seeds {rule}")


def cmd_bench(args: argparse.Namespace) -> int:
    from adavlg.client import AdavlgError
    from services.stack import StackStartError

    try:
        return _bench(args)
    except AdavlgError as exc:  # the stack went away mid-run: finished trials are kept
        raise SystemExit(f"adavlg bench {args.bench_name}: stopped, the stack did not answer: "
                         f"{exc}") from exc
    except StackStartError as exc:
        raise SystemExit(f"adavlg bench {args.bench_name}: the stack did not start: "
                         f"{exc}") from exc


def _bench(args: argparse.Namespace) -> int:
    import sys

    args.argv_tail = sys.argv[3:] if len(sys.argv) > 3 else []
    check_bench_flags(args)
    out = Path(args.out or f"docs/results/{args.bench_name}.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    if args.bench_name == "mapper":
        from services.mapper.bench import run_mapper_bench, write_markdown

        hands = args.hands.split(",") if args.hands else ["parallel", "dh3", "allegro",
                                                           "inspire"]
        rows = run_mapper_bench(hands=hands, repeats=args.repeats)
        result = {"bench": "mapper", **run_provenance(),
                  "command": f"adavlg bench mapper --out {out}", "rows": rows}
        out.write_text(json.dumps(result, indent=2) + "\n")
        md = out.with_suffix(".md")
        md.write_text(write_markdown(result))
        print(md.read_text())
        return 0
    if args.bench_name == "clutter":
        return bench_clutter(args, out)
    if args.bench_name == "type-priors":
        return bench_type_priors(args, out)
    if args.bench_name == "scorer":
        import torch

        from services.scorer.bench import SPEED_REPEATS, markdown, run_scorer_bench, write

        repeats = SPEED_REPEATS if args.speed_repeats is None else args.speed_repeats
        if repeats < 1:
            raise SystemExit(f"--speed-repeats: {repeats} is not a positive count")
        torch.set_num_threads(2)
        weights = Path(args.weights)
        weights_or_exit(weights)  # one line now rather than a traceback after the HOI
        if not any(has_trial_shards(Path(args.data, split))
                   for split in ("validation", "heldout")):
            raise SystemExit(f"--data {args.data}: no validation/ or heldout/ trial shards")
        result = {"bench": "scorer", **run_provenance(), "weights": str(weights),
                  "command": " ".join(["adavlg", "bench", "scorer", *args.argv_tail]),
                  **run_scorer_bench(weights, Path(args.data), out.with_suffix(".png"),
                                     speed_repeats=repeats)}
        write(result, out)
        print(markdown(result, out.with_suffix(".png").name))
        return 0
    if args.bench_name == "functionality":
        return bench_functionality(args, out)
    if args.bench_name == "language":
        return bench_language(args, out)
    if args.bench_name == "tracking":
        return bench_tracking(args, out)
    if args.bench_name == "dynamic":
        return bench_dynamic(args, out)
    if args.bench_name == "e2e":
        from services.bench_e2e import run_e2e_bench

        return run_e2e_bench(out, repeats=args.repeats)
    raise SystemExit(f"unknown benchmark {args.bench_name}")


def bench_functionality(args: argparse.Namespace, out: Path) -> int:
    """Paper Table 2 on our instruction sets: both splits unless --split names one."""
    from services.reasoner.bench import markdown, plot, run_functionality_bench

    if args.split == "train":
        raise SystemExit("--split: the instruction sets are validation and heldout (the "
                         "knowledge base is the training side)")
    splits = [args.split] if args.split else ["validation", "heldout"]
    hands = args.hands.split(",") if args.hands else ["parallel", "dh3", "allegro", "inspire"]
    result = {"bench": "functionality", **run_provenance(),
              "command": " ".join(["adavlg", "bench", "functionality", *args.argv_tail]),
              **run_functionality_bench(splits, hands)}
    out.write_text(json.dumps(result, indent=1) + "\n")
    plot(result, out.with_suffix(".png"))
    md = out.with_suffix(".md")
    md.write_text(markdown(result) + f"\n![accuracies]({out.with_suffix('.png').name})\n")
    print(md.read_text())
    return 0


def bench_language(args: argparse.Namespace, out: Path) -> int:
    """Paper Table 3 in PyBullet: instructions naming objects of cluttered scenes, mode
    functional against a live stack (started here when none answers)."""
    from services.stack import stack_client
    from sim_harness.language import run_language_bench, table_markdown

    hands = (args.hand or "dh3,allegro,inspire,parallel").split(",")
    split = args.split or "heldout"
    if split == "train":
        raise SystemExit("--split: validation or heldout (train objects taught the models)")
    records_path = out.with_suffix(".trials.jsonl")
    rows = []
    with stack_client() as client:
        for hand in hands:
            summary, _ = run_language_bench(client, hand, split, args.scenes, args.seed,
                                            records_path=records_path)
            rows.append(summary)
    result = {"bench": "language", **run_provenance(), "seed": args.seed,
              "command": " ".join(["adavlg", "bench", "language", *args.argv_tail]),
              "rows": rows}
    out.write_text(json.dumps(result, indent=2) + "\n")
    md = out.with_suffix(".md")
    md.write_text("# Language-guided target grasping (paper Table 3, PyBullet)\n\n"
                  f"`{result['command']}` at commit `{result['commit'][:12]}`; "
                  "success = the named object grasped and lifted; 'on the part' = the "
                  "contact lies on the part a person would hold for the task.\n\n"
                  + table_markdown(rows) + "\n\nPaper (Isaac Sim, GraspNet-1B / "
                  "GraspClutter6D): DH3 88.9 / 84.9 %, Allegro 82.2 / 76.4 %, Inspire 86.9 / "
                  "82.6 %.\n")
    print(md.read_text())
    return 0


def bench_tracking(args: argparse.Namespace, out: Path) -> int:
    """Paper Table 4 in PyBullet: clips of moving cluttered scenes, 2-3 objects tracked at
    once over gRPC TrackGrasp against a live stack (started here when none answers)."""
    from services.stack import stack_client
    from sim_harness.tracking import (
        FRAME_DT_S,
        FRAMES,
        PROFILES,
        run_tracking_bench,
        summarise,
        table_markdown,
    )

    hand = args.hand or "parallel"
    known_hands_or_exit("--hand", [hand])
    split = args.split or "heldout"
    if split == "train":
        raise SystemExit("--split: validation or heldout")
    records_path = out.with_suffix(".clips.jsonl")
    rows = []
    with stack_client() as client:
        for profile in PROFILES:
            rows.append(summarise(run_tracking_bench(client, hand, split, args.scenes,
                                                     args.seed, profile, records_path)))
    result = {"bench": "tracking", **run_provenance(), "seed": args.seed, "hand": hand,
              "frames": FRAMES, "frame_dt_s": FRAME_DT_S,
              "profiles": {k: {"speed_m_s": v[0], "turn_deg_s": v[1], "objects": v[2]}
                           for k, v in PROFILES.items()},
              "command": " ".join(["adavlg", "bench", "tracking", *args.argv_tail]),
              "rows": rows}
    out.write_text(json.dumps(result, indent=2) + "\n")
    md = out.with_suffix(".md")
    md.write_text(
        "# Grasp tracking (paper Table 4, PyBullet)\n\n"
        f"`{result['command']}` at commit `{result['commit'][:12]}`; clips of {FRAMES} "
        f"frames at {1 / FRAME_DT_S:g} Hz, the scene moving rigidly on the table; the top "
        f"{10} grasps of each tracked object ({hand}) followed over gRPC TrackGrasp. "
        "'static' keeps the first plan's grasps (no temporal prior). Update rate = 1 / the "
        "tracker's median time per frame and session; latency = frame sent -> update "
        "received.\n\n" + table_markdown(rows) + "\n\nPaper (GraspNet-1B, moving "
        "camera): MGTA 1.0, e_trans 0.22-0.28 cm, e_rot 3.28-3.68 deg; real robot 5 Hz.\n")
    print(md.read_text())
    return 0


def bench_dynamic(args: argparse.Namespace, out: Path) -> int:
    """Grasp success on a moving object: the tracked grasp vs the first plan's vs a new
    plan, against a live stack (started here when none answers)."""
    from services.stack import stack_client
    from sim_harness.dynamic import MOTIONS, run_dynamic_bench, summarise, table_markdown

    hands = (args.hand or "parallel,dh3,allegro,inspire").split(",")
    split = args.split or "heldout"
    if split == "train":
        raise SystemExit("--split: validation or heldout")
    records_path = out.with_suffix(".trials.jsonl")
    rows = []
    with stack_client() as client:
        for hand in hands:
            for motion in MOTIONS:
                rows.append(summarise(run_dynamic_bench(client, hand, split, args.scenes,
                                                        args.seed, motion, records_path)))
    result = {"bench": "dynamic", **run_provenance(), "seed": args.seed,
              "command": " ".join(["adavlg", "bench", "dynamic", *args.argv_tail]),
              "rows": rows}
    out.write_text(json.dumps(result, indent=2) + "\n")
    md = out.with_suffix(".md")
    md.write_text(
        "# Dynamic grasping (PyBullet)\n\n"
        f"`{result['command']}` at commit `{result['commit'][:12]}`; per scene one object "
        "planned on (TrackGrasp), the scene moved (conveyor 2-5 cm/s, or a 3-5 cm / 15-25 "
        "deg shove), then stopped and grasped: 'tracked' executes the last update's top "
        "grasp, 'static' the first plan's, 'replan' a fresh plan's on the last frame. "
        "Success = the object lifted.\n\n" + table_markdown(rows) + "\n\nPaper (real "
        "robot): conveyor functional grasping at 5 Hz updates; disturbances 89.7 %.\n")
    print(md.read_text())
    return 0


def bench_type_priors(args: argparse.Namespace, out: Path) -> int:
    """Per-type grasp reliability on training objects; feeds the pre-scorer ranking."""
    from services.stack import stack_client
    from sim_harness.calibrate import calibrate_hand, calibration_document

    if args.split not in (None, "train"):
        # the priors rank served candidates: objects outside training must not shape them
        raise SystemExit(f"--split {args.split}: type priors are measured on training "
                         "objects only")
    hands = (args.hand or "parallel,dh3,allegro,inspire").split(",")
    seed = args.seed if args.seed < 1_000_000 else 0  # training scene seeds
    results = {}
    with stack_client() as client:
        for hand in hands:
            results[hand] = calibrate_hand(client, hand, args.scenes, seed,
                                           level=args.level or "random")
    doc = calibration_document(results, args.scenes, seed, run_provenance(),
                               level=args.level or "random")
    doc["command"] = " ".join(["adavlg", "bench", "type-priors", *args.argv_tail])
    # Hands this run did not measure keep theirs, in the result and in the served file (a run
    # for one new hand used to drop every other hand's priors); each hand names its run.
    for d in doc["hands"].values():
        d["command"], d["commit"] = doc["command"], doc["commit"]
    earlier = json.loads(out.read_text()) if out.is_file() else {}
    doc["hands"] = {**{h: {"command": earlier.get("command", ""),
                           "commit": earlier.get("commit", ""), **d}
                       for h, d in earlier.get("hands", {}).items()}, **doc["hands"]}
    out.write_text(json.dumps(doc, indent=2) + "\n")
    # The gateway's pre-scorer ranking reads the priors from its package (or
    # $ADAVLG_TYPE_PRIORS, as it does).
    from services.gateway.orchestrator import TYPE_PRIORS_PATH
    from services.runtime.config import env_str

    served_path = Path(env_str("ADAVLG_TYPE_PRIORS", str(TYPE_PRIORS_PATH)))
    served = json.loads(served_path.read_text()) if served_path.is_file() else {}
    served_hands = {**served.get("hands", {}),
                    **{h: {"priors": doc["hands"][h]["priors"]} for h in results}}
    served_path.write_text(json.dumps(
        {"source": str(out), "split": "train", "commit": doc["commit"],
         "hands": served_hands}, indent=2) + "\n")
    lines = ["| hand | type | trials | successes | prior |", "|---|---|---|---|---|"]
    for h, d in doc["hands"].items():  # every hand of the merged result
        for t, c in d["counts"].items():
            lines.append(f"| {h} | {t} | {c['trials']} | {c['successes']} | "
                         f"{d['priors'][t]:.2f} |")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


def bench_clutter(args: argparse.Namespace, out: Path) -> int:
    """Clutter grasping in PyBullet against a live stack (started here when none answers).

    Rows of other rankings already in ``out`` are kept, so one file holds the comparison."""
    from adavlg.client import GraspClient
    from services.gateway.orchestrator import ROBUST_TOP, load_type_priors
    from services.mapper.server import TABLE_SKIM
    from services.perception.instances import DEFAULT_SEGMENTATION
    from services.runtime.config import env_int, env_str, gateway_http_url, service_addr
    from services.stack import running_stack
    from sim_harness.loop import run_clutter_bench

    hands = (args.hand or "parallel,dh3,allegro,inspire").split(",")
    levels = (args.level or "dense,random,loose").split(",")
    split = args.split or "heldout"
    records_path = out.with_suffix(".trials.jsonl")
    image_dir = out.parent / f"{out.stem}_images" if args.images else None
    # The type-prior ranking is what the gateway falls back to when no scorer model is served.
    env = {"cgr_type_prior": {"ADAVLG_SCORER_WEIGHTS": "none"},
           "scorer_type_prior": {"ADAVLG_GATEWAY_SCORER_RANKING": "scorer_type_prior"},
           "scorer": {"ADAVLG_GATEWAY_SCORER_RANKING": "scorer"}}[args.ranking]
    weights = ""
    if args.ranking != "cgr_type_prior":  # which model ranked: resumed trials must match it
        import hashlib

        from services.scorer.model import SERVED_WEIGHTS
        path = Path(os.environ.get("ADAVLG_SCORER_WEIGHTS") or SERVED_WEIGHTS)
        weights = (f"{path.name}@{hashlib.sha256(path.read_bytes()).hexdigest()[:12]}"
                   if path.is_file() else str(path))
    # the gateway's robust re-ranking (how many leading candidates it re-scores at shifted
    # poses); a stack already running is assumed to have been started with the same setting
    robust_top = env_int("ADAVLG_GATEWAY_ROBUST_TOP", ROBUST_TOP)
    # likewise the mapper's table-skimming depth for low objects
    table_skim = env_str("ADAVLG_MAPPER_TABLE_SKIM", TABLE_SKIM)
    # and perception's instance segmentation
    segmentation = env_str("ADAVLG_PERCEPTION_SEGMENTATION", DEFAULT_SEGMENTATION)
    settings = {"robust_top": robust_top, "table_skim": table_skim, "segmentation": segmentation,
                # the robot's, not the stack's: how far the executed pose misses the planned one
                "arm_error_m_deg": [args.arm_error_mm / 1000, args.arm_error_deg]}
    # A hand without measured type priors is ranked without them: the gateway's fallback.
    priors = load_type_priors()
    expected = {h: args.ranking if h in priors or args.ranking == "scorer" else
                {"scorer_type_prior": "scorer", "cgr_type_prior": "cgr_probability"}[args.ranking]
                for h in hands}
    rows = []
    with running_stack(env=env) as _, GraspClient(gateway_http_url(), service_addr("gateway"),
                                                  timeout_s=120) as client:
        for hand in hands:
            for level in levels:
                summary, _ = run_clutter_bench(client, hand, split, level, args.scenes,
                                               args.seed, mode=args.mode, image_dir=image_dir,
                                               records_path=records_path,
                                               ranking=expected[hand],
                                               scorer_weights=weights, settings=settings)
                if summary["ranking"] not in ("", expected[hand]):
                    raise SystemExit(f"asked for ranking {expected[hand]}, the stack ranked by "
                                     f"{summary['ranking']}: restart it (or stop it and let "
                                     "the bench start its own)")
                summary["ranking"] = expected[hand]
                if weights:
                    summary["scorer_weights"] = weights
                    summary["robust_top"] = robust_top
                summary["table_skim"] = table_skim
                summary["segmentation"] = segmentation
                summary["arm_error_mm"], summary["arm_error_deg"] = (args.arm_error_mm,
                                                                     args.arm_error_deg)
                rows.append(summary)

    def row_key(r: dict[str, Any]) -> tuple:
        return r.get("hand"), r.get("level"), r.get("mode"), *clutter_table_of(r)

    previous = json.loads(out.read_text()).get("rows", []) if out.is_file() else []
    fresh = {row_key(r) for r in rows}
    kept = [r for r in previous if row_key(r) not in fresh]
    result = {"bench": "clutter", **run_provenance(), "seed": args.seed,
              "command": " ".join(["adavlg", "bench", "clutter", *args.argv_tail]),
              "rows": kept + rows}
    out.write_text(json.dumps(result, indent=2) + "\n")
    md = write_clutter_report(result["rows"], out)
    print(md)
    print(f"chart: {out.with_suffix('.png')}")
    return 0


def clutter_table_of(r: dict[str, Any]) -> tuple:
    """The table a clutter row belongs to (rows from before the arm error: none)."""
    return r["ranking"], r["split"], r.get("arm_error_mm", 0.0), r.get("arm_error_deg", 0.0)


def write_clutter_report(rows: list[dict[str, Any]], out: Path) -> str:
    """The Markdown tables (``out``.md) and the bar chart (``out``.png) of clutter rows, one
    table and one bar series per ranking / split / arm error; returns the Markdown."""
    from sim_harness.loop import plot_clutter, table_markdown

    tables, charted = [], []
    groups = sorted({clutter_table_of(r) for r in rows}, key=lambda g: (g[0] != "scorer", *g))
    for group in groups:
        ranking, split, error_mm, error_deg = group
        sub = [r for r in rows if clutter_table_of(r) == group]
        weights = sorted({r.get("scorer_weights", "") for r in sub} - {""})
        models = [f"model {', '.join(weights)}"] if weights else (
            [] if ranking.startswith("cgr_") else ["an earlier model"])
        robust = sorted({r.get("robust_top", 0) for r in sub} - {0})
        models += [f"top {', '.join(map(str, robust))} re-ranked by mean beta at shifted "
                   "poses"] if robust else []
        skims = sorted({r.get("table_skim", "off") for r in sub} - {"off"})
        models += [f"mapper table-skim depth: {', '.join(skims)}"] if skims else []
        segs = sorted({r.get("segmentation", "euclidean") for r in sub} - {"euclidean"})
        models += [f"{', '.join(segs)} segmentation"] if segs else []
        by = f" ({', '.join(models)})" if models else ""
        arm = (f", arm error {error_mm:g} mm / {error_deg:g}°" if error_mm or error_deg
               else "")
        tables.append(table_markdown(sub, f"Clutter grasping, {split} split, top-1 "
                                          f"success (trials), ranking {ranking}{by}, "
                                          f"mode {sub[0]['mode']}{arm}"))
        charted.append((f"{split}: {ranking}{by}{arm}", sub))
    md = "\n".join(tables)
    out.with_suffix(".md").write_text(md)
    plot_clutter(charted, out.with_suffix(".png"))
    return md


def has_trial_shards(root: Path) -> bool:
    return next(root.glob("*/shard_*.jsonl"), None) is not None


def trial_shards_or_exit(root: Path, flag: str = "--data") -> None:
    """Stop with one line unless ``root`` holds <hand>/shard_*.jsonl trial shards."""
    if not has_trial_shards(root):
        raise SystemExit(f"{flag} {root}: no <hand>/shard_*.jsonl trial shards there")


def weights_or_exit(path: Path, flag: str = "--weights") -> Any:
    """The decision model in ``path``, or one line saying why it cannot be used."""
    from services.scorer.model import WeightsError, load_model

    try:
        return load_model(path)
    except (OSError, WeightsError) as exc:
        raise SystemExit(f"{flag}: {exc}") from exc


def _in_range_or_exit(args: argparse.Namespace, bounds: dict[str, tuple[float, float]]) -> None:
    """Each named flag's value within [lo, hi] (finite), or one line naming the flag."""
    for name, (lo, hi) in bounds.items():
        value = getattr(args, name.replace("-", "_"))
        if not (math.isfinite(value) and lo <= value <= hi):
            raise SystemExit(f"--{name}: {value} is outside [{lo:g}, {hi:g}]")


def cmd_scorer(args: argparse.Namespace) -> int:
    import importlib.util

    if importlib.util.find_spec("ray") is None:
        raise SystemExit("adavlg scorer gen-data runs on Ray: pip install -e '.[datagen]'")
    from services.scorer.datagen import check_objects, gen_data, parse_objects

    hands = args.hands.split(",")
    known_hands_or_exit("--hands", hands)
    counts_or_exit((("--trials", args.trials), ("--per-shard", args.per_shard),
                    ("--workers", args.workers)))
    out = Path(args.out or f"{TRIALS_ROOT}/{args.split}")
    objects = None
    if args.objects is not None:
        if args.trials is not None or args.scenes != "single":
            raise SystemExit("--objects: one single-object shard of --per-shard trials per "
                             "object; drop --trials and --scenes")
        try:  # SplitError is a ValueError
            objects = parse_objects(args.objects)
            check_objects(objects, args.split)
        except ValueError as e:
            raise SystemExit(f"adavlg scorer gen-data --objects: {e}") from e
    from services.scorer.cluster import ClusterError

    try:
        stats = gen_data(out, hands, args.trials or 1000, args.per_shard, args.workers,
                         args.address, args.seed, split=args.split,
                         candidates_from=args.candidates_from, scenes=args.scenes,
                         objects=objects)
    except ClusterError as e:
        raise SystemExit(f"adavlg scorer gen-data {e}") from e
    print(json.dumps({"hands": hands, **stats}, indent=2))
    return 0


def training_jobs(suite: str, hands: list[str], extra: list[str], out: Path,
                  ) -> list[tuple[str, list[str], Path]]:
    """(kind, training hands, weights path) of each model a `scorer train` run makes: the
    joint model at ``out`` on every hand, and beside it ``single_<h>.pt`` / ``loho_<h>.pt``
    for each hand of ``hands`` -- never for an ``extra`` hand, which only adds training data
    (a leave-one-hand-out model still trains on it)."""
    kinds = [k for k in suite.split(",") if k]
    unknown = sorted(set(kinds) - {"joint", "single", "loho"})
    if unknown:
        raise ValueError(f"unknown model kind {unknown[0]!r} (joint, single, loho)")
    own = [h for h in hands if h not in extra]
    every = own + [h for h in extra if h not in own]
    jobs: list[tuple[str, list[str], Path]] = [("joint", every, out)] if "joint" in kinds else []
    if "single" in kinds:
        jobs += [("single", [h], out.parent / f"single_{h}.pt") for h in own]
    if "loho" in kinds:
        jobs += [("loho", [o for o in every if o != h], out.parent / f"loho_{h}.pt")
                 for h in own]
    return jobs


def training_roots(spec: str) -> list[tuple[Path, int]]:
    """``--data`` of `scorer train`: a comma list of trial roots, each optionally ``*K`` to
    count its trials K times (e.g. the few clutter-scene trials beside many single-object
    ones) -> [(root, K)]."""
    out = []
    for item in (s.strip() for s in spec.split(",")):
        if not item:
            continue
        root, star, times = item.partition("*")
        if star and not (times.isdigit() and int(times) >= 1):
            raise ValueError(f"'{item}': the repeat count after '*' must be a whole number ≥ 1")
        out.append((Path(root), int(times or 1)))
    if not out:
        raise ValueError("name at least one directory of training shards")
    return out


def cmd_scorer_train(args: argparse.Namespace) -> int:
    """HOI from training records -> decision model weights + model card (or the whole suite:
    joint, single-hand and leave-one-hand-out models, for `bench scorer`)."""
    import torch

    from services.scorer.hoi import MAX_CONTACTS
    from services.scorer.model import ModelConfig
    from services.scorer.train import (
        cached_dataset,
        check_clutter_segment,
        concat_datasets,
        foreign_objects,
        load_records,
        train_with_card,
    )

    # Every check below fails before minutes of HOI extraction.
    _in_range_or_exit(args, {"epochs": (1, 1e6), "lr": (1e-9, 1.0),
                             "coord-noise-m": (0.0, 0.05), "contact-dropout": (0.0, 0.95),
                             "occlusion": (0.0, 1.0), "dim": (1, 4096), "k": (1, 64),
                             "layers": (1, 64), "threads": (1, 256)})
    torch.set_num_threads(args.threads)
    try:
        training_jobs(args.suite or "joint", [], [], Path(args.out))
    except ValueError as exc:
        raise SystemExit(f"--suite: {exc}") from exc
    try:
        check_clutter_segment(args.clutter_segment)
    except ValueError as exc:
        raise SystemExit(f"--clutter-segment: {exc}") from exc
    if not 1 <= args.max_contacts <= MAX_CONTACTS:
        raise SystemExit(f"--max-contacts: {args.max_contacts} is outside 1-{MAX_CONTACTS} "
                         f"(the HOI datasets keep {MAX_CONTACTS} contacts per trial)")
    if args.attention_keys is not None and not 1 <= args.attention_keys <= args.max_contacts:
        raise SystemExit(f"--attention-keys: {args.attention_keys} is outside "
                         f"1-{args.max_contacts} (--max-contacts)")
    try:
        weighted = training_roots(args.data)
    except ValueError as exc:
        raise SystemExit(f"--data: {exc}") from exc
    roots = [root for root, _ in weighted]
    for root in roots:
        trial_shards_or_exit(root)
        foreign = foreign_objects(load_records(root))
        if foreign:
            kind, seed, split = foreign[0]
            raise SystemExit(f"--data {root}: {len(foreign)} object(s) outside the training "
                             f"split, e.g. {kind} {seed} ({split}); only training-split trials "
                             "may train a model")
    ds = concat_datasets([part for root, times in weighted
                          for part in [cached_dataset(root, args.closing,
                                                      args.clutter_segment)] * times])
    data = roots[0]
    evals = {split: cached_dataset(data.parent / split, args.closing, args.clutter_segment)
             for split in ("validation", "heldout") if (data.parent / split).is_dir()}
    present = sorted(set(ds.hands.tolist()))
    hands = args.hands.split(",") if args.hands else present
    extra = [h for h in (args.extra_hands or "").split(",") if h]
    for flag, named in (("--hands", hands), ("--extra-hands", extra)):
        missing = [h for h in named if h not in present]
        if missing:
            raise SystemExit(f"{flag}: no training records of hand '{missing[0]}' in {args.data} "
                             f"(hands there: {', '.join(present)})")
    config = ModelConfig(dim=args.dim, k=args.k, layers=args.layers,
                         object_context=args.object_context,
                         uncapped_count=args.uncapped_count, closing=args.closing,
                         max_contacts=args.max_contacts, attention_keys=args.attention_keys)
    for kind, train_hands, path in training_jobs(args.suite or "joint", hands, extra,
                                                 Path(args.out)):
        print(f"training {path} on {','.join(train_hands)}", file=sys.stderr)
        card = train_with_card(ds, train_hands, path, config, args.epochs, args.lr, evals,
                               {"data": args.data, "command": " ".join(["adavlg", *sys.argv[1:]]),
                                **run_provenance()}, args.coord_noise_m,
                               args.contact_dropout, args.mirror_loho and kind == "loho",
                               args.occlusion, args.label_weights, args.seed)
        print(json.dumps({"weights": card["weights"], "hands": train_hands,
                          "eval": card["eval"]}, indent=2))
    return 0


def cmd_scorer_eval(args: argparse.Namespace) -> int:
    """Accuracy and ROC-AUC per hand of a model on a root's trials, with the ROC-AUC of the two
    analytic baselines on the same trials (e.g. for a hand just added, before any training)."""
    import numpy as np

    from services.scorer.train import (
        build_dataset,
        evaluate,
        force_closure_score,
        load_records,
        predict,
        roc_auc,
    )

    model = weights_or_exit(Path(args.weights))
    trial_shards_or_exit(Path(args.data))
    ds = build_dataset(load_records(Path(args.data)))
    rows = evaluate(predict(model, ds.features, ds.mask, ds.up_grasp, ds.object_grasp,
                             ds.counts), ds)
    for name, score in (("cgr_probability", ds.cgr_probability),
                        ("force_closure", force_closure_score(ds))):
        for hand, row in rows.items():
            sel = (ds.hands == hand) & np.isfinite(score)
            row[f"{name}_auc"] = roc_auc(score[sel], ds.labels[sel]) if sel.any() else None
    print(json.dumps({"weights": args.weights, "data": args.data, "per_hand": rows}, indent=2))
    return 0


def cmd_scorer_relabel(args: argparse.Namespace) -> int:
    from services.scorer.datagen import relabel

    src, dst = Path(args.data), Path(args.out)
    if src.resolve() == dst.resolve():
        raise SystemExit("--out: write the relabelled trials to a new root, not over --data")
    trial_shards_or_exit(src)
    print(json.dumps(relabel(src, dst, args.workers), indent=2))
    return 0


def cmd_scorer_replay(args: argparse.Namespace) -> int:
    """Label repeatability: the ceiling on any scorer's accuracy against these labels."""
    from services.scorer.datagen import label_agreement

    try:
        mm = [float(x) for x in args.jitter_mm.split(",")]
        deg = [float(x) for x in args.jitter_deg.split(",")]
    except ValueError as exc:
        raise SystemExit(f"--jitter-mm / --jitter-deg: {exc}") from exc
    if len(deg) == 1:
        deg *= len(mm)
    if len(deg) != len(mm) or min(mm + deg) < 0:
        raise SystemExit("--jitter-deg: give one angle, or one per --jitter-mm, all ≥ 0")
    jitters = [(0.0, 0.0)] + [(m / 1000, d) for m, d in zip(mm, deg, strict=True)]
    rows = label_agreement(Path(args.data), jitters, args.workers)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    command = " ".join(["adavlg", *sys.argv[1:]])
    out.write_text(json.dumps({"bench": "scorer_labels", **run_provenance(),
                               "command": command, "rows": rows}, indent=2) + "\n")
    lines = ["# Label repeatability", "",
             "Every recorded trial run again with the same protocol in a fresh world: exactly "
             "(jitter 0), and with the hand base moved and turned by a small amount in a "
             "random direction. Agreement a = fraction of replays giving the recorded label. "
             "If a grasp the scorer cannot tell apart from its replay holds with probability "
             "p, two runs agree with probability p^2 + (1-p)^2 and the best possible guess is "
             "right with probability max(p, 1-p); by Jensen, no scorer's accuracy against "
             "such labels exceeds (1 + sqrt(2a - 1)) / 2 (the ceiling column).", "",
             f"`{command}`", "", "| hand | split | jitter | trials | agreement | ceiling |",
             "|---|---|---|---|---|---|"]
    lines += [f"| {r['hand']} | {r['split']} | {r['jitter_m'] * 1000:g} mm / "
              f"{r['jitter_deg']:g}° | {r['trials']} | {r['agreement']:.1%} | "
              f"{r['accuracy_ceiling']:.1%} |" for r in rows]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print(out.with_suffix(".md").read_text())
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    from sim_harness.cli import register as register_sim

    register_sim(sub)

    p = sub.add_parser("scorer", help="decision model: trial data, training, evaluation")
    ss = p.add_subparsers(dest="scorer_command", required=True)
    g = ss.add_parser("gen-data", help="trial-and-error data on training objects, on Ray")
    g.add_argument("--trials", type=int, default=None, help="trials per hand (default 1000)")
    g.add_argument("--objects", default=None,
                   help="one shard per listed object instead of objects drawn at random: "
                        "kind:seed or kind:first-last (inclusive), comma-separated, or "
                        "@file with such entries; each must belong to --split")
    g.add_argument("--per-shard", type=int, default=40, help="trials per shard (one object)")
    g.add_argument("--candidates-from", choices=("rendered", "mesh"), default="rendered",
                   help="plan the candidates on what the camera rig sees of the object (as "
                        "in service) or on its complete surface")
    g.add_argument("--scenes", choices=("single", "clutter"), default="single",
                   help="each shard's object alone on the table, or one object of a "
                        "generated cluttered scene of the split (neighbours hide parts of it "
                        "and stand in the hand's way)")
    g.add_argument("--workers", type=int, default=2, help="local Ray workers")
    g.add_argument("--address", default=None, help="Ray cluster address (default: local)")
    g.add_argument("--hands", default="parallel,dh3,allegro,inspire")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--split", default="train", choices=["train", "validation", "heldout"],
                   help="object split (train for training; the others only for evaluation)")
    g.add_argument("--out", default=None, help=f"default {TRIALS_ROOT}/<split>")
    g.set_defaults(func=cmd_scorer)
    t = ss.add_parser("train", help="train the decision model on training-split trials")
    t.add_argument("--data", default=f"{TRIALS_ROOT}/train",
                   help="comma list of trial roots, e.g. data/scorer/train,"
                        "data/scorer/train_rendered (training-split objects only); root*K "
                        "counts that root's trials K times")
    t.add_argument("--hands", default=None,
                   help="train on these hands only (default: every hand in --data)")
    t.add_argument("--epochs", type=int, default=40)
    t.add_argument("--lr", type=float, default=3e-3)
    t.add_argument("--coord-noise-m", type=float, default=0.005,
                   help="training noise on contact coordinates (the paper: 5 mm)")
    t.add_argument("--contact-dropout", type=float, default=0.0,
                   help="drop up to this fraction of each training sample's contacts")
    t.add_argument("--occlusion", type=float, default=0.0,
                   help="cut this fraction of the training samples by a random plane, as a "
                        "neighbour or the view hides one side of the object in clutter")
    t.add_argument("--label-weights", choices=("balanced", "natural"), default="balanced",
                   help="balanced: positives and negatives of each hand weigh the same (beta "
                        "under a 50 %% prior); natural: as often as they occur, so beta is "
                        "the chance that such a candidate holds")
    t.add_argument("--mirror-loho", action="store_true",
                   help="leave-one-hand-out models: reflect training samples at random in "
                        "the grasp frame, to face a hand they never saw (the joint and "
                        "single models, whose hands are known, do better without)")
    t.add_argument("--extra-hands", default=None,
                   help="comma list of hands whose trials train every model of the run but "
                        "which get no single or leave-one-hand-out model of their own (e.g. "
                        "a user-added hand that widens the hand-shape diversity)")
    t.add_argument("--suite", nargs="?", const="joint,single,loho", default=None,
                   help="also single_<hand>.pt and loho_<hand>.pt beside --out; a "
                        "comma list (joint,single,loho) trains only those kinds, e.g. to "
                        "split the suite over two processes")
    t.add_argument("--dim", type=int, default=32, help="feature width")
    t.add_argument("--k", type=int, default=8, help="attention neighbours")
    t.add_argument("--layers", type=int, default=1, help="attention blocks")
    t.add_argument("--object-context", action="store_true",
                   help="the model also sees the object cloud's centroid and extent in the "
                        "grasp frame")
    t.add_argument("--uncapped-count", action="store_true",
                   help="the cardinality MLP sees the contact count before the cut to 64 "
                        "contacts (the contact area), not the kept contacts")
    t.add_argument("--max-contacts", type=int, default=64,
                   help="contacts per candidate the model takes (a uniform subset of the "
                        "HOI's 64; attention costs the square of it)")
    t.add_argument("--seed", type=int, default=0,
                   help="training seed: initial weights, batch order and augmentation draws "
                        "(every committed model used 0)")
    t.add_argument("--attention-keys", type=int, default=None,
                   help="attention keys per candidate: each contact attends to its k nearest "
                        "among the first N (a uniform subset); all contacts are still "
                        "embedded and pooled (default: every contact)")
    t.add_argument("--closing", action="store_true",
                   help="3 more channels per contact: where its hand point moves as the "
                        "fingers squeeze (cached apart, in hoi_closing.npz)")
    t.add_argument("--clutter-segment", default="perceived",
                   help="clutter trials' object cloud: perceived (perception's instance with "
                        "the Euclidean clustering the served model was trained with), "
                        "perceived_crease (with the crease segmentation perception serves) "
                        "or rendered (the ground-truth pixels)")
    t.add_argument("--threads", type=int, default=2, help="torch threads")
    t.add_argument("--out", default=DEFAULT_WEIGHTS)
    t.set_defaults(func=cmd_scorer_train)
    e = ss.add_parser("eval", help="accuracy and ROC-AUC per hand on a split's trials")
    e.add_argument("--weights", default=DEFAULT_WEIGHTS)
    e.add_argument("--data", default=f"{TRIALS_ROOT}/validation")
    e.set_defaults(func=cmd_scorer_eval)
    rl = ss.add_parser("relabel", help="run every recorded trial of a root again with the "
                                       "current labelling protocol into a new root "
                                       "(resumable)")
    rl.add_argument("--data", required=True, help="root of <hand>/shard_*.jsonl trials")
    rl.add_argument("--out", required=True, help="where the relabelled shards go")
    rl.add_argument("--workers", type=int, default=2, help="local processes")
    rl.set_defaults(func=cmd_scorer_relabel)
    r = ss.add_parser("replay", help="how often the recorded labels repeat: every trial of a "
                                     "split run again, exactly and with a small pose jitter")
    r.add_argument("--data", default=f"{TRIALS_ROOT}/heldout")
    r.add_argument("--jitter-mm", default="0.5",
                   help="comma list of jitter sizes (mm), one replay of every trial each")
    r.add_argument("--jitter-deg", default="1.0",
                   help="comma list of jitter angles (degrees), one per --jitter-mm (or one "
                        "for all)")
    r.add_argument("--workers", type=int, default=2, help="local processes")
    r.add_argument("--out", default="docs/results/scorer_labels_repeat_v2.json")
    r.set_defaults(func=cmd_scorer_replay)
    p = sub.add_parser("demo", help="start the stack, check it, run the main job, stop it")
    p.add_argument("--out", default="docs/demo", help="directory for pictures and results")
    p.add_argument("--timeout", type=float, default=90.0, help="start-up budget, seconds")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("plans", help="the gateway's kept plans: list them, or write one's "
                                     "3-D viewer page")
    p.add_argument("request_id", nargs="?", default=None,
                   help="a plan's request id: write its viewer page (default: list plans)")
    p.add_argument("--limit", type=int, default=20, help="plans listed, newest first")
    p.add_argument("--out", default=None, help="viewer file (default plan-<request_id>.html)")
    p.add_argument("--top", type=int, default=5, help="grasps drawn, best first")
    p.add_argument("--replay", action="store_true",
                   help="plan the kept request again on the stack as it is now (a new model, "
                        "new settings) and compare the grasps; the viewer shows the new plan")
    p.set_defaults(func=cmd_plans)

    p = sub.add_parser("hands", help="hand models: list, build lookup tables, add a hand")
    hs = p.add_subparsers(dest="hands_command", required=True)
    hs.add_parser("list", help="list every hand (built-in and user)")
    b = hs.add_parser("build", help="(re)build lookup tables and report widths and errors")
    b.add_argument("names", nargs="*", help="hands to build (default: all)")
    a = hs.add_parser("add", help="register a hand from a URDF + spec and build its tables")
    a.add_argument("urdf")
    a.add_argument("spec")
    a.add_argument("--overwrite", action="store_true")
    p.set_defaults(func=cmd_hands)

    p = sub.add_parser("bench", help="run a benchmark, write docs/results/NAME.json and .md")
    p.add_argument("bench_name", choices=["mapper", "clutter", "e2e", "type-priors", "scorer",
                                          "functionality", "language", "tracking",
                                          "dynamic"])
    p.add_argument("--weights", default=DEFAULT_WEIGHTS,
                   help="scorer: the joint model; single_<hand>.pt and loho_<hand>.pt beside it "
                        "are the single-hand and leave-one-hand-out models")
    p.add_argument("--data", default=TRIALS_ROOT, help="scorer: root of <split>/ trial shards")
    p.add_argument("--out", default=None, help="result JSON (default docs/results/NAME.json)")
    p.add_argument("--hands", default=None,
                   help="mapper, functionality: comma-separated hands")
    p.add_argument("--repeats", type=int, default=20)
    p.add_argument("--speed-repeats", type=int, default=None,
                   help="scorer: timed passes per speed setting, the median reported "
                        "(default services.scorer.bench.SPEED_REPEATS, 5)")
    p.add_argument("--hand", default=None, help="clutter: hand(s), comma-separated")
    p.add_argument("--level", default=None, help="clutter: dense,random,loose (default all)")
    p.add_argument("--split", default=None, choices=["train", "validation", "heldout"],
                   help="clutter: object and scene split (default heldout); "
                        "type-priors: train only; functionality: validation or heldout "
                        "(default both)")
    p.add_argument("--scenes", type=int, default=20)
    p.add_argument("--seed", type=int, default=1_000_000)
    p.add_argument("--mode", default="cluttered", choices=["cluttered", "oracle_interface"])
    p.add_argument("--images", action="store_true", help="clutter: a PNG per trial")
    p.add_argument("--ranking", default="scorer_type_prior",
                   choices=["scorer", "scorer_type_prior", "cgr_type_prior"],
                   help="clutter: rank by the decision model, or by CGR x type prior (the "
                        "fallback without a scorer model)")
    p.add_argument("--arm-error-mm", type=float, default=0.0,
                   help="clutter: the executed hand pose misses the planned one by this much "
                        "(mm, random direction per hand and scene), as an arm would")
    p.add_argument("--arm-error-deg", type=float, default=0.0,
                   help="clutter: ... and is turned by this much (degrees, random axis)")
    p.set_defaults(func=cmd_bench)
