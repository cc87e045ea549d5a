"""Invalid URDFs and specs are refused with a HandSpecError naming the element or field, before
pytorch-kinematics, the geometry or the table builder can crash (or allocate terabytes) on them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from services.hands import HandSpecError, load_hand
from services.hands.model import load_hand_dir, model_from_text
from services.hands.registry import BUILTIN_DIR
from services.hands.spec import MIN_WIDTH_SPAN_M
from services.hands.tables import build_tables
from services.mapper.core import MapperOptions

PARALLEL = BUILTIN_DIR / "parallel"
URDF = (PARALLEL / "hand.urdf").read_text()
BOX = '<box size="0.022 0.015 0.054"/>'
CAPSULE = '<capsule radius="0.03" length="0.029"/></geometry></collision>'
J1_ENDS = '<parent link="hand"/><child link="finger_right"/>'
J1_TYPE = '<joint name="finger_joint1" type="prismatic">'
MOUNT = ('<link name="world"/><joint name="mount" type="fixed"><parent link="world"/>'
         '<child link="hand"/><origin xyz="0.1 0.2 0.3" rpy="0.3 -0.2 1.0"/></joint>')
ORPHAN = '<link name="orphan"><collision><geometry>' + BOX + '</geometry></collision></link>'


def _spec(**changes: Any) -> dict:
    spec = yaml.safe_load((PARALLEL / "spec.yaml").read_text())
    spec["name"] = "myjaw"
    spec.update(changes)
    return spec


def _load(urdf: str = URDF, spec: dict | None = None, tmp_path: Path = Path(".")) -> None:
    model_from_text(urdf, yaml.safe_dump(spec or _spec()), tmp_path, with_tables=False)


def _urdf(old: str, new: str) -> str:
    assert old in URDF, old
    return URDF.replace(old, new, 1)


URDF_CASES = {
    "limit_not_a_number": (_urdf('lower="0"', 'lower="abc"'),
                           r"urdf\.joint\[finger_joint1\]\.limit\.lower: expected a number"),
    "capsule_radius_not_a_number": (_urdf('<capsule radius="0.03"', '<capsule radius="abc"'),
                                    r"urdf\.link\[hand\]\.collision\[0\]\.capsule\.radius"),
    "missing_child_link": (_urdf('<child link="finger_right"/>', '<child link="nope"/>'),
                           "urdf: joint 'finger_joint1' child link 'nope' does not exist"),
    "missing_parent_link": (_urdf(J1_ENDS, '<parent link="ghost"/><child link="finger_right"/>'),
                            "urdf: joint 'finger_joint1' parent link 'ghost' does not exist"),
    "cycle": (URDF.replace("</robot>", '<joint name="cyc" type="fixed"><parent link='
                           '"finger_right"/><child link="hand"/></joint></robot>'),
              "exactly one root link.*kinematic cycle"),
    "second_root_with_geometry": (URDF.replace("</robot>", ORPHAN + "</robot>"),
                                  r"exactly one root link.*\['hand', 'orphan'\]"),
    "duplicate_link": (URDF.replace("</robot>", '<link name="finger_left"/></robot>'),
                       "urdf: duplicate link name 'finger_left'"),
    "sphere_radius_zero": (_urdf(CAPSULE, '<sphere radius="0"/></geometry></collision>'),
                           r"collision\[0\]\.sphere\.radius: must be > 0"),
    "capsule_radius_zero": (_urdf('<capsule radius="0.03"', '<capsule radius="0"'),
                            r"capsule\.radius: must be > 0"),
    "sphere_radius_nan": (_urdf(CAPSULE, '<sphere radius="nan"/></geometry></collision>'),
                          r"sphere\.radius: must be finite"),
    "box_size_nan": (_urdf(BOX, '<box size="nan 0.015 0.054"/>'), r"box\.size: expected 3 finite"),
    "box_size_negative": (_urdf(BOX, '<box size="-0.022 0.015 0.054"/>'),
                          r"box\.size\[0\]: must be > 0"),
    "box_huge": (_urdf(BOX, '<box size="1e3 1e3 1e3"/>'), r"box\.size\[0\]: 1000\.0 m exceeds"),
    "joint_axis_zero": (_urdf('<axis xyz="0 1 0"/>', '<axis xyz="0 0 0"/>'),
                        r"finger_joint1\]\.axis\.xyz: must be a non-zero vector"),
    "joint_origin_nan": (_urdf('<origin xyz="0 0 0.0584"', '<origin xyz="nan 0 0.0584"'),
                         r"finger_joint1\]\.origin\.xyz: expected 3 finite"),
    "inertial_not_a_number": (_urdf('<mass value="0.015"/>', '<mass value="abc"/>'),
                              "urdf: pytorch-kinematics cannot build the chain"),
    "prismatic_limit_huge": (_urdf('upper="0.04"', 'upper="1e300"'),
                             r"finger_joint1\]\.limit\.upper: 1e\+300 m exceeds the prismatic"),
    "revolute_limit_huge": (_urdf(J1_TYPE, J1_TYPE.replace("prismatic", "revolute")).replace(
        'lower="0"', 'lower="-1e300"', 1),
        r"finger_joint1\]\.limit\.lower: -1e\+300 rad exceeds the revolute joint bound"),
}


@pytest.mark.parametrize("case", sorted(URDF_CASES))
def test_invalid_urdf_is_refused_naming_the_element(case: str, tmp_path: Path) -> None:
    urdf, msg = URDF_CASES[case]
    with pytest.raises(HandSpecError, match=msg):
        _load(urdf, tmp_path=tmp_path)


def _gt(**changes: Any) -> list[dict]:
    gt = _spec()["grasp_types"]
    gt[0].update(changes)
    return gt


def _pads(normal_b: list[float]) -> dict:
    sides = _spec()["grasp_types"][0]["contact_points"]
    sides["side_b"][0]["normal"] = normal_b
    return sides


TWICE = [{"follower": "finger_joint2", "leader": "finger_joint1", "ratio": 2.0}]

SPEC_CASES = {
    "couplings_int": (_spec(couplings=5), "spec.couplings: expected a list, got int"),
    "collision_spheres_int": (_spec(collision_spheres=5),
                              "spec.collision_spheres: expected a list, got int"),
    "collision_spheres_empty": (_spec(collision_spheres=[]),
                                "spec.collision_spheres: must not be empty"),
    "constraints_list": (_spec(grasp_types=_gt(constraints=["x"])),
                         r"grasp_types\[0\]\.constraints: expected a mapping, got list"),
    "equal_joints_int": (_spec(grasp_types=_gt(constraints={"equal": [{"joints": 5}]})),
                         r"constraints\.equal\[0\]\.joints: expected a list"),
    "equal_coeffs_int": (_spec(grasp_types=_gt(constraints={"equal": [
        {"joints": ["finger_joint1"], "coeffs": 1}]})), r"constraints\.equal\[0\]\.coeffs"),
    "feix_str": (_spec(grasp_types=_gt(feix_id="abc")), r"grasp_types\[0\]\.feix_id"),
    "feix_null": (_spec(grasp_types=_gt(feix_id=None)), r"grasp_types\[0\]\.feix_id"),
    "feix_float": (_spec(grasp_types=_gt(feix_id=8.7)), r"grasp_types\[0\]\.feix_id"),
    "feix_negative": (_spec(grasp_types=_gt(feix_id=-5)), r"grasp_types\[0\]\.feix_id"),
    "feix_huge": (_spec(grasp_types=_gt(feix_id=10**30)), r"grasp_types\[0\]\.feix_id"),
    "feix_beyond_taxonomy": (_spec(grasp_types=_gt(feix_id=34)), r"feix_id.*\[1, 33\]"),
    "width_huge": (_spec(grasp_types=_gt(width_range_m=[0.0, 1e9])),
                   r"width_range_m: max 1000000000\.0 m exceeds 0\.5 m"),
    "width_narrower_than_margin": (_spec(grasp_types=_gt(width_range_m=[0.02, 0.025])),
                                   "spans less than 0.01 m"),
    "name_null": (_spec(name=None), "spec.name: expected a string, got None"),
    "unknown_top_key": (_spec(contstraints={}), r"spec: unknown key\(s\) \['contstraints'\]"),
    "unknown_grasp_type_key": (_spec(grasp_types=_gt(contstraints={"fixed": ["finger_joint1"]})),
                               r"grasp_types\[0\]: unknown key\(s\) \['contstraints'\]"),
    "unknown_coupling_key": (_spec(couplings=[{"follower": "finger_joint2", "leader":
                                               "finger_joint1", "ratoi": 2.0}]),
                             r"couplings\[0\]: unknown key\(s\) \['ratoi'\]"),
    "init_config_outside_limits": (_spec(grasp_types=_gt(init_config={"finger_joint1": 5.0})),
                                   r"grasp_types\[0\]\.init_config\.finger_joint1: 5\.0 outside "
                                   r"joint 'finger_joint1' limits \[0\.0, 0\.04\]"),
    "open_config_outside_limits": (_spec(grasp_types=_gt(open_config={"finger_joint1": -0.01})),
                                   r"grasp_types\[0\]\.open_config\.finger_joint1: -0\.01 "
                                   "outside joint 'finger_joint1' limits"),
    "init_config_drives_follower_outside_limits": (
        _spec(couplings=TWICE, grasp_types=_gt(open_config={"finger_joint1": 0.02},
                                               init_config={"finger_joint1": 0.03})),
        r"init_config\.finger_joint1: 0\.03 puts follower joint 'finger_joint2' at 0\.06"),
    "base_link_below_a_moving_joint": (_spec(base_link="finger_left"),
                                       "spec.base_link: link 'finger_left' moves with prismatic "
                                       "joint 'finger_joint2'"),
    "pads_facing_the_same_way": (_spec(grasp_types=_gt(contact_points=_pads([0, 1, 0]))),
                                 r"grasp_types\[0\]\.contact_points: .* grasp type "
                                 r"'Prismatic_2_Finger' do not face each other.*\+1\.000"),
    "pads_at_right_angles": (_spec(grasp_types=_gt(contact_points=_pads([0, 0, 1]))),
                             "do not face each other"),
}


@pytest.mark.parametrize("case", sorted(SPEC_CASES))
def test_invalid_spec_is_refused_naming_the_field(case: str, tmp_path: Path) -> None:
    spec, msg = SPEC_CASES[case]
    with pytest.raises(HandSpecError, match=msg):
        _load(spec=spec, tmp_path=tmp_path)


def test_valid_variants_still_load(tmp_path: Path) -> None:
    _load(spec=_spec(name=123), tmp_path=tmp_path)  # YAML int names were accepted as "123"
    _load(spec=_spec(grasp_types=_gt(feix_id=0)), tmp_path=tmp_path)  # hand-specific type
    _load(_urdf(CAPSULE, '<sphere radius="0.03"/></geometry></collision>'), tmp_path=tmp_path)
    # Configurations on a limit up to round-off, and a follower driven onto its limit.
    _load(spec=_spec(grasp_types=_gt(open_config={"finger_joint1": 0.04 + 1e-12})),
          tmp_path=tmp_path)
    _load(spec=_spec(couplings=TWICE, grasp_types=_gt(open_config={"finger_joint1": 0.02})),
          tmp_path=tmp_path)
    # Revolute limits within two turns; pads that oppose only partly (obtuse angle).
    _load(_urdf(J1_TYPE, J1_TYPE.replace("prismatic", "revolute")).replace(
        'upper="0.04"', 'upper="12.5"', 1), tmp_path=tmp_path)
    _load(spec=_spec(grasp_types=_gt(contact_points=_pads([0, -1, 1]))), tmp_path=tmp_path)


def test_base_link_fixed_below_the_root_works_end_to_end(tmp_path: Path) -> None:
    """A base hanging from the URDF root by fixed joints (a 'world' or flange root) is
    supported: everything in the base frame matches the hand without the mount."""
    spec = _spec()
    spec["grasp_types"][0]["width_range_m"] = [0.01, 0.03]  # fast to build
    text = yaml.safe_dump(spec)
    plain = model_from_text(URDF, text, tmp_path / "plain", with_tables=False)
    mounted = model_from_text(URDF.replace("</robot>", MOUNT + "</robot>"), text,
                              tmp_path / "mounted", with_tables=False)
    assert mounted.urdf.links[-1] == "world" and mounted.joint_names == plain.joint_names
    q = np.array([[0.0, 0.0], [0.01, 0.03]])
    assert np.allclose(mounted.link_poses(q, mounted.geom_links),
                       plain.link_poses(q, plain.geom_links), atol=1e-12)
    build_tables(plain)
    build_tables(mounted)
    assert plain.tables is not None and mounted.tables is not None
    for key in ("q_full", "T_base_pcf", "achieved_width_m"):
        assert np.allclose(getattr(mounted.tables, key), getattr(plain.tables, key), atol=1e-9)


def test_min_width_span_is_the_mapper_opening_margin() -> None:
    assert MapperOptions().opening_margin_m == MIN_WIDTH_SPAN_M


@pytest.mark.parametrize("name", sorted(p.name for p in BUILTIN_DIR.iterdir() if p.is_dir()))
def test_builtin_hands_pass_the_strict_checks_with_their_tables(name: str) -> None:
    hand = load_hand(name)
    assert hand.tables is not None  # tables are hashed against the unchanged URDF + spec


def _copy_hand(tmp_path: Path) -> Path:
    d = tmp_path / "myjaw"
    d.mkdir()
    (d / "hand.urdf").write_text(URDF)
    (d / "spec.yaml").write_text(yaml.safe_dump(_spec()))
    return d


def test_truncated_tables_are_a_hand_spec_error(tmp_path: Path) -> None:
    d = _copy_hand(tmp_path)
    (d / "tables.npz").write_bytes((PARALLEL / "tables.npz").read_bytes()[:500])
    with pytest.raises(HandSpecError, match=r"tables\.npz: unreadable"):
        load_hand_dir(d)


def test_non_utf8_urdf_is_a_hand_spec_error(tmp_path: Path) -> None:
    d = _copy_hand(tmp_path)
    (d / "hand.urdf").write_bytes(URDF.encode().replace(b"parallel", b"par\xffallel", 1))
    with pytest.raises(HandSpecError, match=r"hand\.urdf: not UTF-8"):
        load_hand_dir(d)
