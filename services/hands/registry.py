"""Hand registry: built-in hands (``services/hands/builtin/<name>``) plus user hands in
``$ADAVLG_HANDS_DIR`` (default ``~/.local/share/adavlg/hands``), one directory per hand with
``hand.urdf``, ``spec.yaml`` and ``tables.npz``."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from services.hands.model import HandModel, load_hand_dir, model_from_text
from services.hands.spec import HandSpecError

BUILTIN_DIR = Path(__file__).resolve().parent / "builtin"
_CACHE: dict[tuple[str, str], HandModel] = {}


def user_hands_dir() -> Path:
    return Path(os.environ.get("ADAVLG_HANDS_DIR", "~/.local/share/adavlg/hands")).expanduser()


def _hand_dirs() -> dict[str, Path]:
    dirs: dict[str, Path] = {}
    for root in (user_hands_dir(), BUILTIN_DIR):  # built-ins win on a name clash
        if root.is_dir():
            for d in sorted(root.iterdir()):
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


def add_hand(urdf_path: str | Path, spec_path: str | Path, overwrite: bool = False) -> HandModel:
    """Validate a URDF + spec, copy them into the user hand directory, build the lookup
    tables and return the loaded model. The hand name comes from ``spec.name``."""
    from services.hands.tables import build_tables

    urdf_text, spec_text = Path(urdf_path).read_text(), Path(spec_path).read_text()
    with tempfile.TemporaryDirectory() as tmp:
        probe = model_from_text(urdf_text, spec_text, Path(tmp), with_tables=False)
    name = probe.name
    if not name.replace("_", "").replace("-", "").isalnum():
        raise HandSpecError(f"spec.name: '{name}' must be alphanumeric (plus '_' or '-')")
    if (BUILTIN_DIR / name).exists():
        raise HandSpecError(f"spec.name: '{name}' is a built-in hand")
    dest = user_hands_dir() / name
    if dest.exists() and not overwrite:
        raise HandSpecError(f"spec.name: hand '{name}' already exists in {dest.parent}")
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(urdf_path, dest / "hand.urdf")
    shutil.copyfile(spec_path, dest / "spec.yaml")
    model = load_hand_dir(dest, with_tables=False)
    build_tables(model)
    clear_cache()
    return load_hand(name)
