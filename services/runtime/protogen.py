"""Generate the Python stubs of ``proto/adavlg/v1`` into ``clients/python`` (or check them).

``python -m services.runtime.protogen`` regenerates; ``--check`` regenerates into a temporary
directory and fails (exit 1) listing every committed stub that differs or is missing.
"""

from __future__ import annotations

import argparse
import filecmp
import sys
import tempfile
from pathlib import Path

from grpc_tools import protoc

ROOT = Path(__file__).resolve().parents[2]
PROTO_DIR = ROOT / "proto"
OUT_DIR = ROOT / "clients" / "python"
STUB_DIR = OUT_DIR / "adavlg" / "v1"


def generate(out_dir: Path) -> list[Path]:
    protos = sorted((PROTO_DIR / "adavlg" / "v1").glob("*.proto"))
    well_known = Path(protoc.__file__).parent / "_proto"
    args = ["grpc_tools.protoc", f"-I{PROTO_DIR}", f"-I{well_known}",
            f"--python_out={out_dir}", f"--pyi_out={out_dir}", f"--grpc_python_out={out_dir}",
            *(str(p.relative_to(PROTO_DIR)) for p in protos)]
    if protoc.main(args) != 0:
        raise RuntimeError("protoc failed")
    return sorted((out_dir / "adavlg" / "v1").glob("*_pb2*.py*"))


def stale_stubs() -> list[str]:
    """Names of committed stubs that differ from a fresh generation (or are missing/extra)."""
    with tempfile.TemporaryDirectory() as tmp:
        fresh = {p.name: p for p in generate(Path(tmp))}
        committed = {p.name: p for p in STUB_DIR.glob("*_pb2*.py*")}
        problems = [f"missing: {n}" for n in sorted(fresh.keys() - committed.keys())]
        problems += [f"extra: {n}" for n in sorted(committed.keys() - fresh.keys())]
        problems += [f"stale: {n}" for n in sorted(fresh.keys() & committed.keys())
                     if not filecmp.cmp(fresh[n], committed[n], shallow=False)]
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.runtime.protogen")
    parser.add_argument("--check", action="store_true", help="fail if committed stubs are stale")
    args = parser.parse_args(argv)
    if args.check:
        problems = stale_stubs()
        for p in problems:
            print(p, file=sys.stderr)
        if problems:
            print("stubs are stale: run `make protos` and commit", file=sys.stderr)
            return 1
        print("stubs up to date")
        return 0
    for path in generate(OUT_DIR):
        print(path.relative_to(ROOT))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
