"""Hand registry: built-in hands (``services/hands/builtin/<name>``) plus user hands in
``$ADAVLG_HANDS_DIR`` (default ``~/.local/share/adavlg/hands``), one directory per hand with
``hand.urdf``, ``spec.yaml`` and ``tables.npz``."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from services.hands.model import HandModel, load_hand_dir, model_from_text, read_text
from services.hands.spec import HandSpecError

BUILTIN_DIR = Path(__file__).resolve().parent / "builtin"
# Well below file-name limits (255 bytes), and short enough to read in a listing.
MAX_NAME_LEN = 64
_CACHE: dict[tuple[str, str], HandModel] = {}


def user_hands_dir() -> Path:
    return Path(os.environ.get("ADAVLG_HANDS_DIR", "~/.local/share/adavlg/hands")).expanduser()


def _hand_dirs() -> dict[str, Path]:
    dirs: dict[str, Path] = {}
    for root in (user_hands_dir(), BUILTIN_DIR):  # built-ins win on a name clash
        if root.is_dir():
            for d in sorted(root.iterdir()):
                # Dot directories are add_hand's work in progress (or its leftovers).
                if d.name.startswith("."):
                    continue
                if (d / "hand.urdf").exists() and (d / "spec.yaml").exists():
                    dirs[d.name] = d
    return dirs


def list_hands() -> list[str]:
    """Names of all loadable hands, sorted."""
    return sorted(_hand_dirs())


def hand_dir(name: str) -> Path:
    dirs = _hand_dirs()
    if name not in dirs:
        raise KeyError(f"unknown hand '{name}' (known: {sorted(dirs)})")
    return dirs[name]


def load_hand(name: str, with_tables: bool = True) -> HandModel:
    """Load (and cache) a hand by name. Raises KeyError for an unknown hand."""
    d = hand_dir(name)
    key = (str(d), str(with_tables))
    if key not in _CACHE:
        model = load_hand_dir(d, with_tables=with_tables)
        if model.name != name:
            raise HandSpecError(f"spec.name: '{model.name}' does not match directory '{name}'")
        _CACHE[key] = model
    return _CACHE[key]


def clear_cache() -> None:
    _CACHE.clear()


def check_hand_name(name: str) -> None:
    """Refuse a user hand name that is not a safe, distinct directory name."""
    if len(name) > MAX_NAME_LEN:
        raise HandSpecError(f"spec.name: '{name[:20]}...' is longer than {MAX_NAME_LEN} characters")
    if not name.replace("_", "").replace("-", "").isalnum():
        raise HandSpecError(f"spec.name: '{name}' must be alphanumeric (plus '_' or '-')")
    builtins = {d.name.lower(): d.name for d in BUILTIN_DIR.iterdir() if d.is_dir()}
    if name.lower() in builtins:
        # On a case-insensitive file system the two would share a directory; on any other
        # they are too easily confused.
        match = builtins[name.lower()]
        same = "" if match == name else f" (differs from '{match}' only by case)"
        raise HandSpecError(f"spec.name: '{name}' is a built-in hand{same}")


def add_hand(urdf_path: str | Path, spec_path: str | Path, overwrite: bool = False) -> HandModel:
    """Validate a URDF + spec, copy them into the user hand directory, build the lookup
    tables and return the loaded model. The hand name comes from ``spec.name``.

    Atomic: everything is built in a dot directory beside the target and renamed into place
    only once the tables are written, so a failure (or Ctrl-C) leaves no half-written hand and
    an overwritten hand intact."""
    from services.hands.tables import build_tables

    urdf_text, spec_text = read_text(Path(urdf_path)), read_text(Path(spec_path))
    with tempfile.TemporaryDirectory() as tmp:
        probe = model_from_text(urdf_text, spec_text, Path(tmp), with_tables=False)
    name = probe.name
    check_hand_name(name)
    root = user_hands_dir()
    dest = root / name
    if dest.exists() and not overwrite:
        raise HandSpecError(f"spec.name: hand '{name}' already exists in {root}")
    root.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{name}.new-", dir=root))  # same file system
    try:
        # Write the validated text, so the stored files are exactly what was checked.
        (work / "hand.urdf").write_text(urdf_text, encoding="utf-8")
        (work / "spec.yaml").write_text(spec_text, encoding="utf-8")
        # The validated model itself is built (in the work directory): its tables are read
        # back into it on writing, so the hand is not parsed again to check them.
        probe.directory = work
        build_tables(probe)
        if probe.tables is None:
            raise HandSpecError(f"tables.npz: built in {work} but does not load back")
        _swap_into_place(work, dest)
    finally:
        shutil.rmtree(work, ignore_errors=True)
        clear_cache()
    return load_hand(name)


def _swap_into_place(work: Path, dest: Path) -> None:
    """Rename ``work`` to ``dest``; an existing ``dest`` is moved aside first and restored if
    the second rename fails (POSIX cannot rename a directory onto a non-empty one)."""
    if not dest.exists():
        work.rename(dest)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{dest.name}.old-", dir=dest.parent))
    old.rmdir()
    dest.rename(old)
    try:
        work.rename(dest)
    except BaseException:
        old.rename(dest)
        raise
    shutil.rmtree(old, ignore_errors=True)
