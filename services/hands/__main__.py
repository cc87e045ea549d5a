"""``python -m services.hands build [NAME ...]`` rebuilds lookup tables and prints reports;
``python -m services.hands add URDF SPEC`` registers a user hand; ``list`` lists hands."""

from __future__ import annotations

import argparse
import sys

from services.hands.registry import add_hand, list_hands
from services.hands.spec import HandSpecError
from services.hands.tables import build_tables, format_report

# What bad input raises: invalid URDF/spec (HandSpecError), unreadable or missing files
# (OSError), an unknown hand name (KeyError). Anything else is a bug and keeps its traceback.
EXPECTED_ERRORS = (HandSpecError, OSError, KeyError)


def error_line(exc: BaseException) -> str:
    """One line for stderr: KeyError quotes its message, OSError names the file."""
    if isinstance(exc, KeyError) and exc.args:
        msg = str(exc.args[0])
    elif isinstance(exc, OSError) and exc.filename is not None:
        msg = f"{exc.filename}: {exc.strerror or exc}"
    else:
        msg = str(exc)
    return "error: " + " ".join(msg.split())


def build_cli(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.hands")
    sub = parser.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("build", help="(re)build lookup tables")
    b.add_argument("names", nargs="*", help="hands to build (default: all)")
    a = sub.add_parser("add", help="add a user hand from URDF + spec")
    a.add_argument("urdf")
    a.add_argument("spec")
    a.add_argument("--overwrite", action="store_true")
    sub.add_parser("list", help="list hands")
    args = parser.parse_args(argv)
    try:
        if args.cmd == "list":
            print("\n".join(list_hands()))
        elif args.cmd == "add":
            model = add_hand(args.urdf, args.spec, overwrite=args.overwrite)
            print(f"added hand '{model.name}' at {model.directory}")
        else:
            for name in args.names or list_hands():
                print(format_report(build_tables(name)))
    except EXPECTED_ERRORS as exc:
        print(error_line(exc), file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(build_cli())
