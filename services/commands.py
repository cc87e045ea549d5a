"""Sub-commands of `adavlg` beyond the runtime ones: hands, bench, demo."""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
from pathlib import Path

import numpy as np


def cmd_demo(args: argparse.Namespace) -> int:
    from services.demo import run_demo

    return run_demo(out_dir=args.out, timeout_s=args.timeout)


def cmd_hands(args: argparse.Namespace) -> int:
    from services.hands.__main__ import build_cli

    argv = [args.hands_command]
    if args.hands_command == "build":
        argv += args.names
    elif args.hands_command == "add":
        argv += [args.urdf, args.spec] + (["--overwrite"] if args.overwrite else [])
    return build_cli(argv)


def run_provenance() -> dict[str, str]:
    """Commit and machine recorded with every benchmark result."""
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                                check=True).stdout.strip()
        dirty = bool(subprocess.run(["git", "status", "--porcelain"], capture_output=True,
                                    text=True).stdout.strip())
    except (OSError, subprocess.CalledProcessError):
        commit, dirty = "unknown", False
    return {"commit": commit + ("-dirty" if dirty else ""), "machine": platform.machine(),
            "processor": platform.processor() or platform.machine(),
            "cpus": str(os.cpu_count()), "python": platform.python_version()}


def cmd_bench(args: argparse.Namespace) -> int:
    import sys

    args.argv_tail = sys.argv[3:] if len(sys.argv) > 3 else []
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

        from services.scorer.bench import markdown, run_scorer_bench, write

        torch.set_num_threads(2)
        weights = Path(args.weights)
        result = {"bench": "scorer", **run_provenance(), "weights": str(weights),
                  "command": " ".join(["adavlg", "bench", "scorer", *args.argv_tail]),
                  **run_scorer_bench(weights, Path(args.data)),
                  "not_measured": ["single-hand models", "leave-one-hand-out",
                                   "cgr_probability baseline (not in the trial records yet)"]}
        write(result, out)
        print(markdown(result))
        return 0
    if args.bench_name == "e2e":
        from services.bench_e2e import run_e2e_bench

        return run_e2e_bench(out, repeats=args.repeats)
    raise SystemExit(f"unknown benchmark {args.bench_name}")


def bench_type_priors(args: argparse.Namespace, out: Path) -> int:
    """Per-type grasp reliability on training objects; feeds the pre-scorer ranking."""
    from adavlg.client import GraspClient
    from services.runtime.config import gateway_http_url, service_addr
    from services.stack import running_stack
    from sim_harness.calibrate import calibrate_hand, calibration_document

    hands = (args.hand or "parallel,dh3,allegro,inspire").split(",")
    seed = args.seed if args.seed < 1_000_000 else 0  # training scene seeds
    results = {}
    with running_stack() as _, GraspClient(gateway_http_url(), service_addr("gateway"),
                                           timeout_s=120) as client:
        for hand in hands:
            results[hand] = calibrate_hand(client, hand, args.scenes, seed,
                                           level=args.level or "random")
    doc = calibration_document(results, args.scenes, seed, run_provenance(),
                               level=args.level or "random")
    doc["command"] = " ".join(["adavlg", "bench", "type-priors", *args.argv_tail])
    out.write_text(json.dumps(doc, indent=2) + "\n")
    # The gateway's pre-scorer ranking reads the priors from its package.
    from services.gateway.orchestrator import TYPE_PRIORS_PATH

    TYPE_PRIORS_PATH.write_text(json.dumps(
        {"source": str(out), "split": "train", "commit": doc["commit"],
         "hands": {h: {"priors": d["priors"]} for h, d in doc["hands"].items()}},
        indent=2) + "\n")
    lines = ["| hand | type | trials | successes | prior |", "|---|---|---|---|---|"]
    for h, d in doc["hands"].items():
        for t, c in d["counts"].items():
            lines.append(f"| {h} | {t} | {c['trials']} | {c['successes']} | "
                         f"{d['priors'][t]:.2f} |")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


def bench_clutter(args: argparse.Namespace, out: Path) -> int:
    """Clutter grasping in PyBullet against a live stack (started here when none answers)."""
    from adavlg.client import GraspClient
    from services.runtime.config import gateway_http_url, service_addr
    from services.stack import running_stack
    from sim_harness.loop import run_clutter_bench, table_markdown

    hands = (args.hand or "parallel,dh3,allegro,inspire").split(",")
    levels = (args.level or "dense,random,loose").split(",")
    records_path = out.with_suffix(".trials.jsonl")
    image_dir = out.parent / f"{out.stem}_images" if args.images else None
    rows = []
    with running_stack() as _, GraspClient(gateway_http_url(), service_addr("gateway"),
                                           timeout_s=120) as client:
        for hand in hands:
            for level in levels:
                summary, _ = run_clutter_bench(client, hand, args.split, level, args.scenes,
                                               args.seed, mode=args.mode, image_dir=image_dir,
                                               records_path=records_path)
                summary["ranking"] = args.ranking_label
                rows.append(summary)
    result = {"bench": "clutter", **run_provenance(), "seed": args.seed,
              "command": " ".join(["adavlg", "bench", "clutter", *args.argv_tail]),
              "rows": rows}
    out.write_text(json.dumps(result, indent=2) + "\n")
    md = table_markdown(rows, f"Clutter grasping, {args.split} split, top-1 success "
                              f"(trials), mode {args.mode}")
    out.with_suffix(".md").write_text(md)
    print(md)
    return 0


def cmd_scorer(args: argparse.Namespace) -> int:
    import importlib.util

    if importlib.util.find_spec("ray") is None:
        raise SystemExit("adavlg scorer gen-data runs on Ray: pip install -e '.[datagen]'")
    from services.scorer.datagen import gen_data

    hands = args.hands.split(",")
    out = Path(args.out or f"data/scorer/{args.split}")
    stats = gen_data(out, hands, args.trials, args.per_shard, args.workers,
                     args.address, args.seed, split=args.split)
    print(json.dumps({"hands": hands, **stats}, indent=2))
    return 0


def cmd_scorer_train(args: argparse.Namespace) -> int:
    """HOI from training records -> decision model weights + model card."""
    import torch

    from services.scorer.train import (
        build_dataset,
        evaluate,
        load_records,
        predict,
        save_dataset,
        train_model,
    )

    torch.set_num_threads(2)
    records = load_records(Path(args.data))
    ds = build_dataset(records)
    save_dataset(ds, Path(args.data) / "hoi.npz")
    hands = args.hands.split(",") if args.hands else sorted(set(ds.hands.tolist()))
    keep = np.isin(ds.hands, hands)
    model = train_model(ds.subset(keep), epochs=args.epochs, lr=args.lr)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save(model.state_dict(), out)
    train_rows = evaluate(predict(model, ds.features[keep], ds.mask[keep]), ds.subset(keep))
    card = {"weights": str(out), "hands": hands, "data": args.data, "trials": int(keep.sum()),
            "epochs": args.epochs, "lr": args.lr, **run_provenance(),
            "train_fit": train_rows}
    out.with_suffix(".json").write_text(json.dumps(card, indent=2) + "\n")
    print(json.dumps(card, indent=2))
    return 0


def cmd_scorer_eval(args: argparse.Namespace) -> int:
    import torch

    from services.scorer.model import DecisionModel
    from services.scorer.train import build_dataset, evaluate, load_records, predict

    model = DecisionModel()
    model.load_state_dict(torch.load(args.weights, weights_only=True))
    model.eval()
    ds = build_dataset(load_records(Path(args.data)))
    rows = evaluate(predict(model, ds.features, ds.mask), ds)
    print(json.dumps({"weights": args.weights, "data": args.data, "per_hand": rows}, indent=2))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    from sim_harness.cli import register as register_sim

    register_sim(sub)

    p = sub.add_parser("scorer", help="decision-model data (and, as it lands, training)")
    ss = p.add_subparsers(dest="scorer_command", required=True)
    g = ss.add_parser("gen-data", help="trial-and-error data on training objects, on Ray")
    g.add_argument("--trials", type=int, default=1000, help="trials per hand")
    g.add_argument("--per-shard", type=int, default=40, help="trials per shard (one object)")
    g.add_argument("--workers", type=int, default=2, help="local Ray workers")
    g.add_argument("--address", default=None, help="Ray cluster address (default: local)")
    g.add_argument("--hands", default="parallel,dh3,allegro,inspire")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--split", default="train", choices=["train", "validation", "heldout"],
                   help="object split (train for training; the others only for evaluation)")
    g.add_argument("--out", default=None, help="default data/scorer/<split>")
    g.set_defaults(func=cmd_scorer)
    t = ss.add_parser("train", help="train the decision model on training-split trials")
    t.add_argument("--data", default="data/scorer/train")
    t.add_argument("--hands", default=None, help="train on these hands only")
    t.add_argument("--epochs", type=int, default=40)
    t.add_argument("--lr", type=float, default=1e-3)
    t.add_argument("--out", default="data/scorer/models/decision_model.pt")
    t.set_defaults(func=cmd_scorer_train)
    e = ss.add_parser("eval", help="accuracy and ROC-AUC per hand on a split's trials")
    e.add_argument("--weights", default="data/scorer/models/decision_model_v0.pt")
    e.add_argument("--data", default="data/scorer/validation")
    e.set_defaults(func=cmd_scorer_eval)
    p = sub.add_parser("demo", help="start the stack, check it, run the main job, stop it")
    p.add_argument("--out", default="docs/demo", help="directory for pictures and results")
    p.add_argument("--timeout", type=float, default=90.0, help="start-up budget, seconds")
    p.set_defaults(func=cmd_demo)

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
    p.add_argument("bench_name", choices=["mapper", "clutter", "e2e", "type-priors", "scorer"])
    p.add_argument("--weights", default="data/scorer/models/decision_model_v0.pt",
                   help="scorer: decision model weights")
    p.add_argument("--data", default="data/scorer", help="scorer: root of <split>/ trial shards")
    p.add_argument("--out", default=None, help="result JSON (default docs/results/NAME.json)")
    p.add_argument("--hands", default=None, help="mapper: comma-separated hands")
    p.add_argument("--repeats", type=int, default=20)
    p.add_argument("--hand", default=None, help="clutter: hand(s), comma-separated")
    p.add_argument("--level", default=None, help="clutter: dense,random,loose (default all)")
    p.add_argument("--split", default="heldout", choices=["train", "validation", "heldout"])
    p.add_argument("--scenes", type=int, default=20)
    p.add_argument("--seed", type=int, default=1_000_000)
    p.add_argument("--mode", default="cluttered", choices=["cluttered", "oracle_interface"])
    p.add_argument("--images", action="store_true", help="clutter: a PNG per trial")
    p.add_argument("--ranking-label", default="cgr_probability", help=argparse.SUPPRESS)
    p.set_defaults(func=cmd_bench)
