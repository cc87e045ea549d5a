"""Mapper servicer shell: the table-skim knob is read from the environment and refused by name;
bad wire input is refused naming its field, empty input yields an empty answer."""

from __future__ import annotations

import asyncio
from pathlib import Path

import numpy as np
import pytest
import yaml

from adavlg.codecs import InvalidArgumentError, from_ndarray, to_ndarray, vec3
from adavlg.v1 import mapper_pb2
from services.hands import add_hand
from services.hands.registry import BUILTIN_DIR, clear_cache
from services.mapper import server
from services.mapper.server import run_map, table_skim
from services.runtime.errors import FailedPreconditionError, NotFoundError
from services.runtime.limits import MAX_SCENE_EXTENT_M
from tests.boxes import BOX_SIZE_M, box_cgrs, box_surface


def _low_object_request() -> mapper_pb2.MapRequest:
    """dh3 pinching a 20 mm tall bar from above, on a table at z = 0: the fixed depths either
    reach the table or leave the contacts above the bar."""
    g = np.mgrid[-0.01:0.0101:0.002, -0.04:0.0401:0.002, 0.0:0.0201:0.002].reshape(3, -1).T
    bar = g[(np.abs(g[:, 0]) > 0.0099) | (g[:, 2] > 0.0199)]
    req = mapper_pb2.MapRequest(hand="dh3", table_z_m=0.0)
    req.interface.object.points_m.CopyFrom(to_ndarray(bar, "float32"))
    c = req.interface.cgrs
    c.contact_points_m.CopyFrom(to_ndarray(np.array([[-0.01, 0.0, 0.01]]), "float32"))
    c.approaches.CopyFrom(to_ndarray(np.array([[0.0, 0.0, -1.0]]), "float32"))
    c.baselines.CopyFrom(to_ndarray(np.array([[1.0, 0.0, 0.0]]), "float32"))
    c.widths_m.CopyFrom(to_ndarray(np.array([0.02]), "float32"))
    return req


def test_table_skim_knob_adds_candidates_only_when_on(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ADAVLG_MAPPER_TABLE_SKIM", "off")
    off = run_map(_low_object_request())
    monkeypatch.setenv("ADAVLG_MAPPER_TABLE_SKIM", "fallback")
    on = run_map(_low_object_request())
    fixed = set(np.round(np.array([g.depth_offset_m for g in off.grasps]), 4).tolist())
    extra = [g for g in on.grasps if round(g.depth_offset_m, 4) not in fixed]
    assert not off.grasps and extra and len(on.grasps) == len(extra)
    assert on.stats.generated > off.stats.generated


def test_table_skim_knob_refuses_an_unknown_mode(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ADAVLG_MAPPER_TABLE_SKIM", "sometimes")
    with pytest.raises(ValueError, match=r"ADAVLG_MAPPER_TABLE_SKIM.*off, fallback, all"):
        table_skim()


@pytest.mark.parametrize("with_optional", [False, True])
def test_zero_cgrs_yield_an_empty_response(with_optional: bool) -> None:
    req = _low_object_request()
    c = req.interface.cgrs
    for name, shape in (("contact_points_m", (0, 3)), ("approaches", (0, 3)),
                        ("baselines", (0, 3)), ("widths_m", (0,))):
        getattr(c, name).CopyFrom(to_ndarray(np.zeros(shape), "float32"))
    if with_optional:
        c.contact_probabilities.CopyFrom(to_ndarray(np.zeros(0), "float32"))
        c.instance_ids.CopyFrom(to_ndarray(np.zeros(0), "int64"))
    resp = run_map(req)
    assert not resp.grasps
    assert resp.stats.generated == resp.stats.returned == 0


@pytest.mark.parametrize("points", [[[50.0] * 3, [-50.0] * 3], [[0.0] * 3, [1e30, 0.0, 0.0]],
                                    [[3e38] * 3, [-3e38] * 3]])
@pytest.mark.parametrize("field", ["scene_points_m", "interface.object.points_m"])
def test_clouds_wider_than_the_bound_are_refused_by_name(points: list, field: str) -> None:
    req = _low_object_request()
    target = req.scene_points_m if field == "scene_points_m" else req.interface.object.points_m
    target.CopyFrom(to_ndarray(np.array(points), "float32"))
    with pytest.raises(InvalidArgumentError) as err:
        run_map(req)
    assert err.value.violations[0].field == field
    assert f"<= {MAX_SCENE_EXTENT_M} m" in err.value.violations[0].description


def test_cloud_just_inside_the_bound_is_mapped() -> None:
    half = 0.49 * MAX_SCENE_EXTENT_M
    req = _low_object_request()
    req.scene_points_m.CopyFrom(to_ndarray(np.array([[half] * 3, [-half, -half, 0.03]])))
    assert run_map(req).stats.generated > 0


@pytest.mark.parametrize("value", [2**31, 2**40, -(2**31) - 1])
def test_instance_ids_outside_int32_are_refused_by_name(value: int) -> None:
    req = _low_object_request()
    req.interface.cgrs.instance_ids.CopyFrom(to_ndarray(np.array([value]), "int64"))
    with pytest.raises(InvalidArgumentError) as err:
        run_map(req)
    assert err.value.violations[0].field == "interface.cgrs.instance_ids"
    assert str(value) in err.value.violations[0].description


def test_instance_ids_at_the_int32_limits_are_echoed() -> None:
    req = _low_object_request()
    req.interface.cgrs.instance_ids.CopyFrom(to_ndarray(np.array([2**31 - 1]), "int64"))
    req.constraints.approach_cone_axis.CopyFrom(vec3(np.array([0.0, 0.0, -1.0])))
    req.constraints.max_approach_angle_deg = 90
    resp = run_map(req)
    assert all(g.source.instance_id == 2**31 - 1 for g in resp.grasps)


@pytest.mark.parametrize("scale", [1e308, 1e-310, 1e-12])
def test_approach_cone_axis_works_at_any_scale(monkeypatch: pytest.MonkeyPatch,
                                               scale: float) -> None:
    """A finite non-zero axis means its direction: huge components must not overflow the norm
    (every candidate silently rejected), tiny ones must not be refused."""
    monkeypatch.setenv("ADAVLG_MAPPER_TABLE_SKIM", "fallback")  # so the request has grasps

    def grasps(axis: np.ndarray) -> int:
        req = _low_object_request()
        req.constraints.approach_cone_axis.CopyFrom(vec3(axis))
        req.constraints.max_approach_angle_deg = 10
        return len(run_map(req).grasps)

    unit = grasps(np.array([0.0, 0.0, -1.0]))
    assert unit > 0
    assert grasps(np.array([0.0, 0.0, -scale])) == unit
    assert grasps(np.array([scale, scale, -scale])) == 0  # 55 deg off: outside the cone


def test_zero_approach_cone_axis_is_refused_by_name() -> None:
    req = _low_object_request()
    req.constraints.approach_cone_axis.CopyFrom(vec3(np.zeros(3)))
    req.constraints.max_approach_angle_deg = 90
    with pytest.raises(InvalidArgumentError) as err:
        run_map(req)
    assert err.value.violations[0].field == "constraints.approach_cone_axis"


@pytest.mark.parametrize(("lo", "hi", "rejected"), [(0.01, 0.0, False), (0.03, 0.0, True),
                                                    (0.0, 0.03, False), (0.0, 0.01, True)])
def test_one_sided_width_window_is_open_on_the_other_side(lo: float, hi: float,
                                                          rejected: bool) -> None:
    """0 = no bound on that side (types.proto): min alone (or max alone) filters the 2 cm CGR
    by that side only."""
    req = _low_object_request()
    req.constraints.min_width_m, req.constraints.max_width_m = lo, hi
    stats = run_map(req).stats
    assert stats.generated > 0
    assert stats.rejected_constraints == (stats.generated if rejected else 0)


@pytest.mark.parametrize(("lo", "hi", "field"), [
    (-0.01, 0.0, "constraints.min_width_m"), (float("nan"), 0.0, "constraints.min_width_m"),
    (0.0, float("inf"), "constraints.max_width_m"), (0.0, -1.0, "constraints.max_width_m"),
    (0.05, 0.03, "constraints.max_width_m")])
def test_bad_width_window_names_the_clients_field(lo: float, hi: float, field: str) -> None:
    req = _low_object_request()
    req.constraints.min_width_m, req.constraints.max_width_m = lo, hi
    with pytest.raises(InvalidArgumentError) as err:
        run_map(req)
    assert [v.field for v in err.value.violations] == [field]


@pytest.mark.parametrize("angle", [45.0, -10.0, float("nan")])
def test_approach_angle_without_an_axis_is_refused_by_name(angle: float) -> None:
    """The proto has no default axis ("unset axis = no cone"): an angle alone would be
    silently ignored."""
    req = _low_object_request()
    req.constraints.max_approach_angle_deg = angle
    with pytest.raises(InvalidArgumentError) as err:
        run_map(req)
    assert err.value.violations[0].field == "constraints.max_approach_angle_deg"
    assert "needs approach_cone_axis" in err.value.violations[0].description


def _box_request(shift: np.ndarray | None = None, table: bool = True) -> mapper_pb2.MapRequest:
    """The interface-mode box (tests.boxes) with its analytic CGRs, contacts optionally shifted
    from the 5th CGR on."""
    points, _ = box_surface(BOX_SIZE_M, spacing_m=0.01)
    c = box_cgrs(BOX_SIZE_M, n_per_pair=5)
    p = c["p"].copy()
    if shift is not None:
        p[4:] += shift
    req = mapper_pb2.MapRequest(hand="dh3", table_z_m=0.0) if table else mapper_pb2.MapRequest(
        hand="dh3")
    req.interface.object.points_m.CopyFrom(to_ndarray(points, "float32"))
    g = req.interface.cgrs
    for name, key in (("contact_points_m", None), ("approaches", "a"), ("baselines", "b"),
                      ("widths_m", "w"), ("contact_probabilities", "prob")):
        getattr(g, name).CopyFrom(to_ndarray(p if key is None else c[key], "float32"))
    return req


@pytest.mark.parametrize("shift", [[0.5, 0.0, 0.0], [100.0, 0.0, 0.0], [0.0, 0.0, 0.5],
                                   [-0.03, 0.0, 0.0]])
def test_contacts_off_the_object_are_refused_by_name(shift: list[float]) -> None:
    assert run_map(_box_request()).grasps  # on the box: mapped
    with pytest.raises(InvalidArgumentError) as err:
        run_map(_box_request(np.array(shift)))
    assert err.value.violations[0].field == "interface.cgrs[4].contact_point_m"
    assert "from the object" in err.value.violations[0].description


def test_contacts_within_the_tolerance_or_on_unseen_walls_are_mapped() -> None:
    """1.5 cm off the box's face is within tolerance. A contact low on a wall whose points
    are missing (the cameras saw the top only) is on the object when the table bounds the
    column under the top; without a table it is refused."""
    assert run_map(_box_request(np.array([-0.015, 0.0, 0.0]))).stats.generated > 0
    req = _box_request()
    pts = from_ndarray(req.interface.object.points_m, "points")
    top_only = pts[pts[:, 2] > BOX_SIZE_M[2] - 1e-6]
    req.interface.object.points_m.CopyFrom(to_ndarray(top_only, "float32"))
    assert run_map(req).stats.generated > 0
    req.ClearField("table_z_m")
    with pytest.raises(InvalidArgumentError) as err:
        run_map(req)
    assert err.value.violations[0].field.endswith(".contact_point_m")


def test_contacts_are_not_checked_without_object_points() -> None:
    req = _box_request(np.array([0.5, 0.0, 0.0]))
    req.interface.object.points_m.CopyFrom(to_ndarray(np.zeros((0, 3)), "float32"))
    assert run_map(req).stats.generated > 0


@pytest.mark.parametrize(("core", "wire"), [
    ("cgrs[4].contact_point_m", "interface.cgrs[4].contact_point_m"),
    ("constraints.width_range_m", "constraints.min_width_m"),
    ("constraints.approach_cone_axis", "constraints.approach_cone_axis"),
    ("table", "table_z_m"), ("object_cloud_m", "interface.object.points_m")])
def test_core_fields_map_to_request_paths(core: str, wire: str) -> None:
    assert server.wire_field(core, "scene_points_m") == wire


# --------------------------------------------------------------------------- ListHands/GetHand


def _write_user_hands(root: Path) -> None:
    """One good user hand and four broken ones, written the way an older version or a manual
    edit could leave them (add_hand itself refuses all four)."""
    spec = yaml.safe_load((BUILTIN_DIR / "parallel" / "spec.yaml").read_text())
    spec["name"] = "goodjaw"
    spec["grasp_types"][0]["width_range_m"] = [0.01, 0.03]
    src = root.parent / "goodjaw.yaml"
    src.write_text(yaml.safe_dump(spec))
    add_hand(BUILTIN_DIR / "parallel" / "hand.urdf", src)
    urdf = (BUILTIN_DIR / "parallel" / "hand.urdf").read_bytes()
    for name in ("notables", "badzip", "badutf", "bigfeix"):
        d = root / name
        d.mkdir()
        spec["name"] = name
        spec["grasp_types"][0]["feix_id"] = 10**30 if name == "bigfeix" else 8
        (d / "spec.yaml").write_text(yaml.safe_dump(spec))
        (d / "hand.urdf").write_bytes(urdf.replace(b"parallel", b"par\xffallel", 1)
                                      if name == "badutf" else urdf)
    good_tables = (root / "goodjaw" / "tables.npz").read_bytes()
    (root / "badzip" / "tables.npz").write_bytes(good_tables[:300])


class _Log:
    def __init__(self) -> None:
        self.warnings: list[dict] = []

    def warning(self, event: str, **kw: object) -> None:
        self.warnings.append(kw)


def test_list_hands_skips_broken_user_hands(tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ADAVLG_HANDS_DIR", str(tmp_path / "hands"))
    clear_cache()
    _write_user_hands(tmp_path / "hands")
    log = _Log()
    monkeypatch.setattr(server, "_log", log)
    resp = asyncio.run(server.MapperServicer().ListHands(mapper_pb2.ListHandsRequest(), None))
    names = [h.name for h in resp.hands]
    assert "goodjaw" in names and {"allegro", "dh3", "inspire", "parallel"} <= set(names)
    assert not {"notables", "badzip", "badutf", "bigfeix"} & set(names)
    assert sorted(w["hand"] for w in log.warnings) == ["badutf", "badzip", "bigfeix", "notables"]
    clear_cache()


@pytest.mark.parametrize(("name", "problem"), [
    ("notables", "no lookup tables"), ("badzip", "tables.npz: unreadable"),
    ("badutf", "hand.urdf: not UTF-8"), ("bigfeix", "feix_id"),
])
def test_get_hand_of_a_broken_hand_is_a_failed_precondition(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, name: str, problem: str) -> None:
    monkeypatch.setenv("ADAVLG_HANDS_DIR", str(tmp_path / "hands"))
    clear_cache()
    _write_user_hands(tmp_path / "hands")
    servicer = server.MapperServicer()
    with pytest.raises(FailedPreconditionError, match=f"hand '{name}' is broken: .*{problem}"):
        asyncio.run(servicer.GetHand(mapper_pb2.GetHandRequest(name=name), None))
    with pytest.raises(NotFoundError, match="unknown hand 'nosuch'"):
        asyncio.run(servicer.GetHand(mapper_pb2.GetHandRequest(name="nosuch"), None))
    good = asyncio.run(servicer.GetHand(mapper_pb2.GetHandRequest(name="goodjaw"), None))
    assert good.hand.origin == "user" and good.hand.grasp_types[0].feix_id == 8
    # Map names the broken hand the same way, instead of failing inside the core (INTERNAL).
    req = _low_object_request()
    req.hand = name
    with pytest.raises(FailedPreconditionError, match=f"hand '{name}' is broken"):
        run_map(req)
    clear_cache()
