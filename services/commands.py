"""Sub-commands of `adavlg` beyond the runtime ones: demo (and, as they land, hands, bench)."""

from __future__ import annotations

import argparse


def cmd_demo(args: argparse.Namespace) -> int:
    from services.demo import run_demo

    return run_demo(out_dir=args.out, timeout_s=args.timeout)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="start the stack, check it, run the main job, stop it")
    p.add_argument("--out", default="docs/demo", help="directory for pictures and results")
    p.add_argument("--timeout", type=float, default=90.0, help="start-up budget, seconds")
    p.set_defaults(func=cmd_demo)
