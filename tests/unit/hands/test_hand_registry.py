"""User hands: the data-only LEAP example is added with zero code change and maps grasps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from services.hands import HandSpecError, add_hand, list_hands, load_hand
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
