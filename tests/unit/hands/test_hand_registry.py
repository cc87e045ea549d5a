"""User hands: the data-only LEAP example is added with zero code change and maps grasps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from services.hands import HandSpecError, add_hand, list_hands, load_hand, tables
from services.hands.__main__ import build_cli
from services.hands.registry import clear_cache
from services.mapper.core import CGRs, MapperOptions, map_grasps

LEAP = Path(__file__).resolve().parents[3] / "services" / "hands" / "examples" / "leap"


@pytest.fixture()
def hands_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("ADAVLG_HANDS_DIR", str(tmp_path / "hands"))
    clear_cache()
    yield tmp_path / "hands"
    clear_cache()


def test_leap_example_is_not_built_in(hands_dir: Path) -> None:
    assert "leap" not in list_hands()


def test_add_leap_and_map(hands_dir: Path) -> None:
    model = add_hand(LEAP / "hand.urdf", LEAP / "spec.yaml")
    assert model.name == "leap" and (hands_dir / "leap" / "tables.npz").exists()
    assert "leap" in list_hands()
    hand = load_hand("leap")
    assert hand.tables is not None and len(hand.joint_names) == 16
    n = 20
    w = np.linspace(0.025, 0.075, n)
    cgrs = CGRs(
        np.column_stack([-w / 2, np.zeros(n), np.zeros(n)]),
        np.tile([0.0, 0.0, -1.0], (n, 1)),
        np.tile([1.0, 0.0, 0.0], (n, 1)),
        w,
        np.linspace(0.2, 0.9, n),
    )
    res = map_grasps(cgrs, hand, options=MapperOptions(depths_m=np.linspace(0.0, 0.05, 5),
                                                       opening_margin_m=0.0))
    assert len(res) == n * 2 * 5
    assert res.q_full.shape == (len(res), 16)
    with pytest.raises(HandSpecError, match="already exists"):
        add_hand(LEAP / "hand.urdf", LEAP / "spec.yaml")


# --------------------------------------------------------------------------- add_hand safety

PARALLEL = Path(__file__).resolve().parents[3] / "services" / "hands" / "builtin" / "parallel"


def _jaw_files(tmp_path: Path, name: str = "myjaw", **type_changes: object) -> tuple[Path, Path]:
    """The parallel jaw as a user hand with a narrow (fast to build) width range."""
    spec = yaml.safe_load((PARALLEL / "spec.yaml").read_text())
    spec["name"] = name
    spec["grasp_types"][0].update({"width_range_m": [0.01, 0.03], **type_changes})
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(spec))
    return PARALLEL / "hand.urdf", path


def _snapshot(d: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())}


def test_failed_add_leaves_nothing_behind(hands_dir: Path, tmp_path: Path,
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    def boom(model: object) -> None:
        raise MemoryError("table build ran out of memory")

    monkeypatch.setattr(tables, "build_tables", boom)
    urdf, spec = _jaw_files(tmp_path)
    with pytest.raises(MemoryError):
        add_hand(urdf, spec)
    assert list(hands_dir.iterdir()) == []  # no half-written dir, no temp dir
    assert "myjaw" not in list_hands()
    monkeypatch.undo()
    monkeypatch.setenv("ADAVLG_HANDS_DIR", str(hands_dir))
    assert add_hand(urdf, spec).tables is not None  # a retry needs no --overwrite


@pytest.mark.parametrize("error", [RuntimeError("solver failed"), KeyboardInterrupt()])
def test_failed_overwrite_keeps_the_old_hand(hands_dir: Path, tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch,
                                             error: BaseException) -> None:
    urdf, spec = _jaw_files(tmp_path)
    add_hand(urdf, spec)
    before = _snapshot(hands_dir / "myjaw")

    def boom(model: object) -> None:
        raise error

    monkeypatch.setattr(tables, "build_tables", boom)
    _, spec2 = _jaw_files(tmp_path, width_range_m=[0.01, 0.04])
    with pytest.raises(type(error)):
        add_hand(urdf, spec2, overwrite=True)
    assert sorted(p.name for p in hands_dir.iterdir()) == ["myjaw"]
    assert _snapshot(hands_dir / "myjaw") == before
    clear_cache()
    assert load_hand("myjaw").tables is not None


def test_overwrite_replaces_the_hand(hands_dir: Path, tmp_path: Path) -> None:
    urdf, spec = _jaw_files(tmp_path)
    add_hand(urdf, spec)
    _, spec2 = _jaw_files(tmp_path, width_range_m=[0.01, 0.04])
    model = add_hand(urdf, spec2, overwrite=True)
    assert model.width_ranges_m[0, 1] == 0.04 and model.tables is not None
    assert sorted(p.name for p in hands_dir.iterdir()) == ["myjaw"]


def test_dot_directories_are_not_hands(hands_dir: Path) -> None:
    work = hands_dir / ".myjaw.new-123"
    work.mkdir(parents=True)
    for f in ("hand.urdf", "spec.yaml"):
        (work / f).write_bytes((PARALLEL / f).read_bytes())
    assert ".myjaw.new-123" not in list_hands()


@pytest.mark.parametrize(("name", "msg"), [
    ("a" * 65, "longer than 64 characters"),
    ("Parallel", "differs from 'parallel' only by case"),
    ("parallel", "is a built-in hand"),
    ("../x", "must be alphanumeric"),
])
def test_bad_names_are_refused(hands_dir: Path, tmp_path: Path, name: str, msg: str) -> None:
    urdf, spec = _jaw_files(tmp_path, name="x")
    spec.write_text(spec.read_text().replace("name: x\n", f"name: {name!r}\n"))
    with pytest.raises(HandSpecError, match=msg):
        add_hand(urdf, spec)
    assert not hands_dir.exists() or list(hands_dir.iterdir()) == []


def test_accepted_names_still_work(hands_dir: Path, tmp_path: Path) -> None:
    for name in ("my-jaw_2", "a" * 64):
        assert add_hand(*_jaw_files(tmp_path, name=name)).name == name


def test_interrupted_build_keeps_the_old_tables(hands_dir: Path, tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    add_hand(*_jaw_files(tmp_path))
    d = hands_dir / "myjaw"
    before = _snapshot(d)

    def interrupted(file: object, **arrays: object) -> None:
        # Ctrl-C half-way through the write: a few bytes of zip, then the interrupt.
        if isinstance(file, (str, Path)):
            Path(file).write_bytes(b"PK\x03\x04partial")
        else:
            file.write(b"PK\x03\x04partial")
        raise KeyboardInterrupt

    with monkeypatch.context() as m:
        m.setattr(tables.np, "savez_compressed", interrupted)
        with pytest.raises(KeyboardInterrupt):
            build_cli(["build", "myjaw"])
    assert _snapshot(d) == before  # old tables intact, no temp file left beside them
    clear_cache()
    assert load_hand("myjaw").tables is not None
    assert build_cli(["build", "myjaw"]) == 0
    assert sorted(_snapshot(d)) == ["hand.urdf", "spec.yaml", "tables.npz"]
    # The rename keeps the permissions of a plain write (not a temp file's 0600).
    assert (d / "tables.npz").stat().st_mode == (d / "hand.urdf").stat().st_mode


# --------------------------------------------------------------------------- CLI


@pytest.mark.parametrize("case", ["missing_file", "bad_spec", "duplicate", "unknown_build"])
def test_cli_reports_bad_input_in_one_line(hands_dir: Path, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str],
                                           case: str) -> None:
    urdf, spec = _jaw_files(tmp_path)
    if case == "duplicate":
        add_hand(urdf, spec)
        argv, expect = ["add", str(urdf), str(spec)], "already exists"
    elif case == "missing_file":
        argv, expect = ["add", str(tmp_path / "nope.urdf"), str(spec)], "nope.urdf"
    elif case == "bad_spec":
        spec.write_text(spec.read_text().replace("feix_id: 8", "feix_id: 8.7"))
        argv, expect = ["add", str(urdf), str(spec)], "spec.grasp_types[0].feix_id"
    else:
        argv, expect = ["build", "nosuchhand"], "unknown hand 'nosuchhand'"
    capsys.readouterr()
    assert build_cli(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and expect in err
    assert err.count("\n") == 1 and "Traceback" not in err
