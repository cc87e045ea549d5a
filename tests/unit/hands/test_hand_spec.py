"""Spec validation: every error names the field."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from services.hands import HandSpecError, load_hand
from services.hands.model import model_from_text


def _texts(name: str = "dh3") -> tuple[str, dict]:
    hand = load_hand(name)
    return hand.urdf_text, yaml.safe_load(hand.spec_text)


def _load(urdf: str, spec: dict, tmp_path: Path) -> None:
    model_from_text(urdf, yaml.safe_dump(spec), tmp_path, with_tables=False)


def test_coupling_to_missing_joint(tmp_path: Path) -> None:
    urdf, spec = _texts()
    spec["couplings"][2]["leader"] = "foo"
    msg = r"^spec\.couplings\[2\]\.leader: joint 'foo' not in URDF"
    with pytest.raises(HandSpecError, match=msg):
        _load(urdf, spec, tmp_path)


def test_contact_point_on_missing_link(tmp_path: Path) -> None:
    urdf, spec = _texts()
    spec["grasp_types"][1]["contact_points"]["side_b"][0]["link"] = "nowhere"
    msg = r"grasp_types\[1\]\.contact_points\.side_b\[0\]\.link: link 'nowhere'"
    with pytest.raises(HandSpecError, match=msg):
        _load(urdf, spec, tmp_path)


def test_uncoupled_joint_is_reported(tmp_path: Path) -> None:
    urdf, spec = _texts()
    del spec["couplings"][0]
    with pytest.raises(HandSpecError, match="f3_base' is neither actuated nor coupled"):
        _load(urdf, spec, tmp_path)


def test_bad_width_range_and_fixed_joint(tmp_path: Path) -> None:
    urdf, spec = _texts()
    spec["grasp_types"][0]["width_range_m"] = [0.05, 0.01]
    with pytest.raises(HandSpecError, match=r"grasp_types\[0\]\.width_range_m"):
        _load(urdf, spec, tmp_path)
    urdf, spec = _texts()
    spec["grasp_types"][0]["constraints"]["fixed"] = ["f3_base"]
    with pytest.raises(HandSpecError, match=r"constraints\.fixed\[0\]: 'f3_base' is not actuated"):
        _load(urdf, spec, tmp_path)


def test_contact_links_must_cover_contact_points(tmp_path: Path) -> None:
    urdf, spec = _texts("parallel")
    spec["grasp_types"][0]["contact_links"] = ["finger_left"]
    with pytest.raises(HandSpecError, match="must include the contact point link 'finger_right'"):
        _load(urdf, spec, tmp_path)


def test_unsupported_collision_geometry(tmp_path: Path) -> None:
    urdf, spec = _texts("parallel")
    urdf = urdf.replace('<box size="0.022 0.015 0.054"/>', '<mesh filename="f.stl"/>', 1)
    msg = r"urdf\.link\[finger_right\]\.collision\[0\]\.geometry"
    with pytest.raises(HandSpecError, match=msg):
        _load(urdf, spec, tmp_path)
