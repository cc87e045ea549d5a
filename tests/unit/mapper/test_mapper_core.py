"""Mapper core: pose composition, depth/pre-grasp semantics, filters and input validation."""

from __future__ import annotations

import numpy as np
import pytest

from services.hands import load_hand
from services.mapper.core import (
    CGRs,
    MappedGrasps,
    MapperConstraints,
    MapperInputError,
    MapperOptions,
    SceneDistanceField,
    contacts_off_object,
    table_skim_options,
    unit_vector,
    validate_cgrs,
)
from services.mapper.core import map_grasps as _map_grasps

# These tests pin the paper's setting: five depths over 0..0.05 m.
PAPER = MapperOptions(depths_m=np.linspace(0.0, 0.05, 5))


def map_grasps(*args, **kwargs) -> MappedGrasps:
    kwargs.setdefault("options", PAPER)
    return _map_grasps(*args, **kwargs)


def _cgrs(n: int = 4, width_m: float = 0.04, approach=(0.0, 0.0, -1.0)) -> CGRs:
    w = np.full(n, width_m)
    p = np.column_stack([-w / 2, np.zeros(n), np.full(n, 0.1)])
    return CGRs(
        p, np.tile(approach, (n, 1)), np.tile([1.0, 0.0, 0.0], (n, 1)), w, np.linspace(0.9, 0.3, n)
    )


def test_pcf_lands_on_the_contacts_at_depth_zero() -> None:
    hand = load_hand("parallel")
    res = map_grasps(_cgrs(1), hand, options=MapperOptions(depths_m=np.array([0.0])))
    T = res.T_world_base[0]
    _, T_b_pcf = hand.lookup(np.array([0]), np.array([0.04]))
    T_w_pcf = T @ T_b_pcf[0]
    assert np.allclose(T_w_pcf[:3, 3], [0.0, 0.0, 0.1], atol=1e-9)  # p_c + w/2 v_b
    assert np.allclose(T_w_pcf[:3, 0], [1, 0, 0]) and np.allclose(T_w_pcf[:3, 2], [0, 0, -1])
    assert np.allclose(res.q_full[0], [0.02, 0.02], atol=1e-4)  # 2 x 20 mm jaw opening


def test_depths_move_along_approach_and_pregrasp_backs_off() -> None:
    hand = load_hand("parallel")
    res = map_grasps(_cgrs(1), hand)
    assert len(res) == 5 and res.generated == 5
    order = np.argsort(res.depth_m)
    z = res.T_world_base[order, 2, 3]
    assert np.allclose(np.diff(z), -0.0125)  # approach is -z: deeper = lower
    assert np.allclose(res.T_world_pregrasp[:, 2, 3] - res.T_world_base[:, 2, 3], 0.10)


def test_sorted_by_probability_and_truncated() -> None:
    hand = load_hand("dh3")
    cgrs = _cgrs(6)
    cgrs.probability = np.array([0.1, 0.9, 0.5, 0.7, 0.3, 0.2])
    res = map_grasps(cgrs, hand, constraints=MapperConstraints(max_candidates=7))
    assert len(res) == 7 and res.truncated > 0
    assert np.all(np.diff(res.score) <= 0) and res.score[0] == 0.9
    assert set(res.cgr_index[:5]) == {1}


def test_allowed_types_and_width_filters() -> None:
    hand = load_hand("allegro")
    res = map_grasps(
        _cgrs(3, 0.06),
        hand,
        constraints=MapperConstraints(allowed_grasp_types=["Tripod", "Lateral"]),
    )
    names = {res.grasp_type_names[i] for i in res.grasp_type_index}
    assert names == {"Tripod", "Lateral"}
    assert res.rejected_constraints == res.generated - len(res)
    none = map_grasps(
        _cgrs(3, 0.06), hand, constraints=MapperConstraints(width_range_m=(0.07, 0.1))
    )
    assert len(none) == 0 and none.rejected_constraints == none.generated > 0
    # Adduction_Grip only reaches 0.06 m: a 0.07 m CGR does not generate it.
    wide = map_grasps(_cgrs(1, 0.07), hand)
    assert hand.grasp_type_index("Adduction_Grip") not in set(wide.grasp_type_index)


def test_width_window_with_an_open_upper_bound() -> None:
    hand = load_hand("allegro")
    keep = map_grasps(_cgrs(3, 0.06), hand,
                      constraints=MapperConstraints(width_range_m=(0.05, np.inf)))
    drop = map_grasps(_cgrs(3, 0.06), hand,
                      constraints=MapperConstraints(width_range_m=(0.07, np.inf)))
    assert len(keep) > 0 and keep.rejected_constraints == 0
    assert len(drop) == 0 and drop.rejected_constraints == drop.generated > 0
    for bad in ((np.nan, 0.1), (np.inf, np.inf), (-0.01, 0.1), (0.05, 0.03), (0.0, np.nan)):
        with pytest.raises(MapperInputError, match=r"^constraints\.width_range_m"):
            map_grasps(_cgrs(), hand, constraints=MapperConstraints(width_range_m=bad))


def test_contacts_off_object_uses_the_column_down_a_tilted_table() -> None:
    """Only the top of a box is seen, on a table tilted 45 deg: a contact halfway down its
    unseen wall is on the object given the table, off it without; one below the table or
    beside the box is off either way."""
    n = np.array([0.0, 1.0, 1.0]) / np.sqrt(2)
    u, v = np.array([1.0, 0.0, 0.0]), np.cross(n, [1.0, 0.0, 0.0])
    g = np.linspace(-0.02, 0.02, 9)
    top = (g[:, None, None] * u + g[None, :, None] * v).reshape(-1, 3) + 0.1 * n
    plane = np.append(n, 0.0)
    contacts = np.array([-0.02 * u + 0.05 * n, -0.02 * u - 0.05 * n, -0.05 * u + 0.05 * n,
                         0.1 * n + 0.01 * u])
    on_plane = contacts_off_object(contacts, top, plane, 0.02)
    assert on_plane.tolist() == [False, True, True, False]
    assert contacts_off_object(contacts, top, None, 0.02).tolist() == [True, True, True, False]


def test_approach_cone_rejects_grasps_from_below() -> None:
    hand = load_hand("parallel")
    cone = MapperConstraints(
        approach_cone_axis=np.array([0.0, 0.0, -1.0]), approach_cone_max_angle_rad=np.pi / 2
    )
    down = map_grasps(_cgrs(2, approach=(0.0, 0.0, -1.0)), hand, constraints=cone)
    up = map_grasps(_cgrs(2, approach=(0.0, 0.0, 1.0)), hand, constraints=cone)
    side = map_grasps(_cgrs(2, approach=(0.0, 1.0, 0.0)), hand, constraints=cone)
    assert len(down) == 10 and len(up) == 0 and len(side) == 10
    assert up.rejected_constraints == 10
    tight = MapperConstraints(
        approach_cone_axis=np.array([0.0, 0.0, -1.0]), approach_cone_max_angle_rad=np.deg2rad(30)
    )
    assert len(map_grasps(_cgrs(2, approach=(0.0, 1.0, 0.0)), hand, constraints=tight)) == 0


def test_table_collision_rejects_pose_through_table() -> None:
    hand = load_hand("parallel")
    cgrs = _cgrs(1)  # contact 0.1 m above the floor, approaching downward
    free = map_grasps(cgrs, hand, table=-0.5)
    assert len(free) == 5 and free.rejected_collision == 0
    # Table at z = 0.09: the fingertips (below the contacts) and deeper poses hit it.
    hit = map_grasps(cgrs, hand, table=0.09)
    assert hit.rejected_collision == 5 and len(hit) == 0
    # Same plane as coefficients (n . x + d = 0 with n up).
    hit2 = map_grasps(cgrs, hand, table=np.array([0.0, 0.0, 2.0, -0.18]))
    assert hit2.rejected_collision == 5


def test_scene_cloud_collision() -> None:
    hand = load_hand("parallel")
    cgrs = _cgrs(1)
    # A wall of points through the palm region 0.05-0.15 m above the contact.
    g = np.linspace(-0.1, 0.1, 41)
    wall = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    cloud = np.column_stack([wall, np.full(len(wall), 0.1 + 0.12)])
    res = map_grasps(cgrs, hand, scene_cloud_m=cloud)
    assert 0 < res.rejected_collision < 5  # shallow depths clear the wall, deep ones do not
    assert np.all(res.depth_m >= 0.0)
    far = map_grasps(cgrs, hand, scene_cloud_m=cloud + np.array([0.0, 0.0, 1.0]))
    assert far.rejected_collision == 0


def test_object_touching_fingers_is_not_a_collision() -> None:
    # Points on the two grasped faces (the object is in the scene cloud) must not reject
    # the grasp at depth 0: the fingers touch them but do not penetrate beyond the margin.
    hand = load_hand("parallel")
    g = np.linspace(-0.008, 0.008, 9)
    yz = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    faces = np.concatenate(
        [
            np.column_stack([np.full(len(yz), s * 0.02), yz[:, 0], 0.1 - 0.01 + yz[:, 1]])
            for s in (-1, 1)
        ]
    )
    res = map_grasps(
        _cgrs(1), hand, scene_cloud_m=faces, options=MapperOptions(depths_m=np.array([0.0]))
    )
    assert len(res) == 1


def test_distance_field_matches_brute_force() -> None:
    # A surface cloud (sphere + plane, ~1-2 mm spacing) like a fused camera cloud.
    rng = np.random.default_rng(3)
    d = rng.normal(size=(4000, 3))
    sphere = 0.04 * d / np.linalg.norm(d, axis=1, keepdims=True)
    plane = np.column_stack([rng.uniform(-0.06, 0.06, (4000, 2)), np.full(4000, -0.05)])
    pts = np.concatenate([sphere, plane]).astype(np.float32)
    field = SceneDistanceField(pts, 0.006, 0.02)
    q = rng.uniform(-0.07, 0.07, (5000, 3)).astype(np.float32)
    true = np.linalg.norm(q[:, None] - pts[None], axis=2).min(axis=1)
    err = (field.distance(q) - true)[true < 0.015]
    assert err.size > 1000
    assert err.min() > -0.002  # voxel means sit (nearly) on the surface
    assert err.max() < 0.006 * np.sqrt(3)  # documented worst case
    assert np.median(np.abs(err)) < 0.0015


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda c: c.approach.__setitem__((3, 2), -2.0), "cgrs[3].approach"),
        (lambda c: c.baseline.__setitem__(2, [0.0, 0.0, -1.0]), "cgrs[2].baseline"),
        (lambda c: c.width_m.__setitem__(1, -0.01), "cgrs[1].width_m"),
        (lambda c: c.width_m.__setitem__(0, np.nan), "cgrs[0].width_m"),
        (lambda c: c.contact_point_m.__setitem__((4, 0), np.inf), "cgrs[4].contact_point_m"),
        (lambda c: c.probability.__setitem__(2, 1.5), "cgrs[2].probability"),
        (lambda c: setattr(c, "width_m", c.width_m[:3]), "cgrs.width_m"),
        (lambda c: setattr(c, "approach", c.approach[:, :2]), "cgrs.approach"),
    ],
)
def test_invalid_inputs_name_the_field(mutate, field: str) -> None:
    cgrs = _cgrs(5)
    mutate(cgrs)
    with pytest.raises(MapperInputError) as exc:
        map_grasps(cgrs, load_hand("parallel"))
    assert exc.value.field == field
    assert str(exc.value).startswith(field + ":")


def test_invalid_constraints_and_cloud() -> None:
    hand = load_hand("parallel")
    with pytest.raises(MapperInputError, match=r"constraints\.allowed_grasp_types\[0\]"):
        map_grasps(_cgrs(), hand, constraints=MapperConstraints(allowed_grasp_types=["Ring"]))
    with pytest.raises(MapperInputError, match=r"scene_cloud_m\[1\]"):
        map_grasps(_cgrs(), hand, scene_cloud_m=np.array([[0, 0, 0], [np.nan, 0, 0.0]]))
    with pytest.raises(MapperInputError, match=r"^table"):
        map_grasps(_cgrs(), hand, table=np.array([0.0, 0.0, 0.0, 1.0]))


def test_zero_cgrs_map_to_no_candidates() -> None:
    cgrs = CGRs(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0))
    assert all(len(a) == 0 for a in validate_cgrs(cgrs))
    out = map_grasps(cgrs, load_hand("parallel"), scene_cloud_m=np.zeros((1, 3)), table=0.0,
                     constraints=MapperConstraints(approach_cone_axis=np.array([0, 0, -1.0])))
    assert len(out) == 0 and out.generated == 0


@pytest.mark.parametrize("far", [50.0, 1e30])
@pytest.mark.parametrize("kwarg", ["scene_cloud_m", "object_cloud_m"])
def test_distance_field_grid_is_bounded(far: float, kwarg: str) -> None:
    """A far-away point must be refused by name, not allocate a grid the cube of its span."""
    cloud = np.array([[0.0, 0.0, 0.1], [far, far, far]])
    with pytest.raises(MapperInputError) as exc:
        map_grasps(_cgrs(), load_hand("parallel"), **{kwarg: cloud})
    assert exc.value.field == kwarg
    assert "voxels" in exc.value.message


@pytest.mark.parametrize("scale", [1e308, 1.0, 1e-310])
def test_unit_vector_any_scale(scale: float) -> None:
    np.testing.assert_allclose(unit_vector(np.array([scale, -scale, 0.0])),
                               [2**-0.5, -(2**-0.5), 0.0])


def test_approach_cone_with_huge_axis_keeps_candidates() -> None:
    hand = load_hand("parallel")
    unit, huge = (map_grasps(_cgrs(), hand, constraints=MapperConstraints(
        approach_cone_axis=np.array(axis), approach_cone_max_angle_rad=0.2))
        for axis in ([0.0, 0.0, -1.0], [0.0, 1e300, -1e308]))
    assert len(unit) > 0 and len(huge) == len(unit)


def test_depth_offsets_keep_contacts_on_the_object() -> None:
    """A shallower grasp (negative depth) raises the contacts; above the object's top it must
    be rejected, because the fingers would close on air."""
    hand = load_hand("parallel")
    g = np.mgrid[-0.02:0.0201:0.002, -0.02:0.0201:0.002, 0.0:0.0201:0.002].reshape(3, -1).T
    shell = g[(np.abs(g[:, 0]) > 0.0199) | (np.abs(g[:, 1]) > 0.0199) | (g[:, 2] > 0.0199)]
    cgrs = CGRs(np.array([[-0.02, 0.0, 0.012]]), np.array([[0.0, 0.0, -1.0]]),
                np.array([[1.0, 0.0, 0.0]]), np.array([0.04]), np.array([1.0]))
    opts = MapperOptions(depths_m=np.array([-0.03, -0.005, 0.0]))
    res = map_grasps(cgrs, hand, options=opts, object_cloud_m=shell)
    assert sorted(res.depth_m.tolist()) == [-0.005, 0.0]
    assert res.rejected_collision == 1


# A dh3 pinch 2 cm wide from above, 15 mm over a table at z = 0, and depths that step past
# the one that just clears it.
SKIM_DEPTHS = np.array([-0.02, 0.0, 0.02, 0.04])


def _low_pinch(mode: str) -> MappedGrasps:
    cgrs = CGRs(np.array([[-0.01, 0.0, 0.015]]), np.array([[0.0, 0.0, -1.0]]),
                np.array([[1.0, 0.0, 0.0]]), np.array([0.02]), np.array([1.0]))
    return _map_grasps(cgrs, load_hand("dh3"), table=0.0, options=MapperOptions(
        depths_m=SKIM_DEPTHS, **table_skim_options(mode)))


def test_table_skim_depth_is_the_deepest_that_clears_the_table() -> None:
    """A pinch of a low object from above: the fixed depths either hit the table or leave the
    fingers high; the extra depth puts the lowest sphere 1 mm above the table, no lower."""
    hand, depths = load_hand("dh3"), SKIM_DEPTHS
    fixed, skim = _low_pinch("off"), _low_pinch("all")
    extra = ~np.isin(skim.depth_m, depths)
    assert extra.sum() == len(set(skim.grasp_type_index[extra].tolist())) >= 1
    assert len(skim) == len(fixed) + extra.sum()
    for k in np.flatnonzero(extra):
        t, d = int(skim.grasp_type_index[k]), float(skim.depth_m[k])
        assert depths.min() < d < depths.max()
        lowest = np.inf
        w_open = min(0.02 + MapperOptions().preshape_extra_width_m, hand.width_ranges_m[t, 1])
        for width in (0.02, w_open):
            c_base = hand.lookup_spheres(np.array([t]), np.array([width]))[0]
            c_w = c_base @ skim.T_world_base[k, :3, :3].T + skim.T_world_base[k, :3, 3]
            lowest = min(lowest, float((c_w[:, 2] - hand.sphere_radius_m).min()))
        assert lowest == pytest.approx(0.001, abs=1e-4)
        # every fixed depth deeper than it reaches the table for this type
        deeper = fixed.depth_m[fixed.grasp_type_index == t]
        assert (deeper < d).all()


def test_table_skim_depth_only_where_no_fixed_depth_survives() -> None:
    """In fallback mode a grasp type that keeps a fixed-depth candidate gets no skim
    candidate; in mode "all" every type can; an unknown mode is refused by name."""
    depths = SKIM_DEPTHS
    every, fallback = _low_pinch("all"), _low_pinch("fallback")
    extra = ~np.isin(fallback.depth_m, depths)
    served = set(fallback.grasp_type_index[~extra].tolist())
    assert served, "the fixed depths keep some candidate for this CGR"
    assert not set(fallback.grasp_type_index[extra].tolist()) & served
    assert (~np.isin(every.depth_m, depths)).sum() > extra.sum()
    with pytest.raises(ValueError, match="fallback"):
        table_skim_options("sometimes")
