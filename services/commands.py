"""Sub-commands of `adavlg` beyond the runtime ones: hands, bench, demo."""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
from pathlib import Path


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
    out = Path(args.out or f"docs/results/{args.bench_name}.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    if args.bench_name == "mapper":
        from services.mapper.bench import run_mapper_bench, write_markdown

        hands = args.hands.split(",") if args.hands else None
        rows = run_mapper_bench(hands=hands, repeats=args.repeats)
        result = {"bench": "mapper", **run_provenance(),
                  "command": f"adavlg bench mapper --out {out}", "rows": rows}
        out.write_text(json.dumps(result, indent=2) + "\n")
        md = out.with_suffix(".md")
        md.write_text(write_markdown(result))
        print(md.read_text())
        return 0
    raise SystemExit(f"unknown benchmark {args.bench_name}")


def register(sub: argparse._SubParsersAction) -> None:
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
    p.add_argument("bench_name", choices=["mapper"])
    p.add_argument("--out", default=None, help="result JSON (default docs/results/NAME.json)")
    p.add_argument("--hands", default=None, help="comma-separated hands (default: built-ins)")
    p.add_argument("--repeats", type=int, default=20)
    p.set_defaults(func=cmd_bench)
