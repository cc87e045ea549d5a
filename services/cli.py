"""The `adavlg` command: up, serve, probe, sim, scorer, demo, hands, plans, bench."""

from __future__ import annotations

import argparse
import runpy
import sys

from services.runtime.config import SERVICE_NAMES


def _names(value: str) -> list[str]:
    names = [n.strip() for n in value.split(",") if n.strip()]
    bad = [n for n in names if n not in SERVICE_NAMES]
    if bad:
        raise argparse.ArgumentTypeError(f"unknown service(s) {bad}; choose from "
                                         f"{', '.join(SERVICE_NAMES)}")
    return names


def cmd_up(args: argparse.Namespace) -> int:
    from services.launcher import up

    return up(args.only, start_timeout_s=args.timeout)


def cmd_serve(args: argparse.Namespace) -> int:
    runpy.run_module(f"services.{args.name}", run_name="__main__")
    return 0


def cmd_probe(args: argparse.Namespace) -> int:
    from services.runtime.probe import main

    return main([args.target, args.service])


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="adavlg", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("up", help="start the stack: every service as its own process")
    p.add_argument("--only", type=_names, default=None,
                   help="comma-separated subset, e.g. mapper,gateway")
    p.add_argument("--timeout", type=float, default=60.0, help="start-up budget, seconds")
    p.set_defaults(func=cmd_up)

    p = sub.add_parser("serve", help="run one service in the foreground")
    p.add_argument("name", choices=SERVICE_NAMES)
    p.set_defaults(func=cmd_serve)

    p = sub.add_parser("probe", help="gRPC health check of HOST:PORT")
    p.add_argument("target")
    p.add_argument("service", nargs="?", default="")
    p.set_defaults(func=cmd_probe)

    from services import commands

    commands.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
