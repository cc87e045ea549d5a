"""Lookup tables: reproducible rebuilds, continuity, limits, and the vectorised queries."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from services.hands import list_hands, load_hand
from services.hands.model import load_hand_dir
from services.hands.tables import build_tables, format_report

BUILTIN = ("allegro", "dh3", "inspire", "parallel")


def test_builtin_hands_are_listed() -> None:
    assert set(BUILTIN) <= set(list_hands())
    assert "leap" not in BUILTIN  # the LEAP example is data-only, added by users
    counts = {name: len(load_hand(name).grasp_types) for name in BUILTIN}
    assert counts == {"allegro": 10, "dh3": 4, "inspire": 8, "parallel": 1}


def test_unknown_hand_raises_key_error() -> None:
    with pytest.raises(KeyError, match="unknown hand 'nope'"):
        load_hand("nope")


@pytest.mark.parametrize("name", ["parallel", "dh3"])
def test_rebuild_reproduces_committed_tables(name: str, tmp_path: Path) -> None:
    committed = load_hand(name)
    fresh = load_hand_dir(committed.directory, with_tables=False)
    report = build_tables(fresh, out_path=tmp_path / "tables.npz")
    assert fresh.tables is not None and committed.tables is not None
    assert np.abs(fresh.tables.q_full - committed.tables.q_full).max() <= 1e-3
    assert np.abs(fresh.tables.T_base_pcf - committed.tables.T_base_pcf).max() <= 1e-4
    assert name in format_report(report)
    for t in report.types:
        assert t.worst_width_error_m < 2e-3, t


@pytest.mark.parametrize("name", BUILTIN)
def test_tables_are_continuous_and_within_limits(name: str) -> None:
    hand = load_hand(name)
    tb = hand.tables
    assert tb is not None, "committed tables missing or stale: run python -m services.hands build"
    assert tb.type_names == hand.grasp_type_names
    for t, gt in enumerate(hand.grasp_types):
        n = int(tb.grid_count[t])
        q = tb.q_full[t, :n]
        assert np.all(q >= hand.q_lower - 1e-9) and np.all(q <= hand.q_upper + 1e-9)
        step_rad_per_mm = np.abs(np.diff(q, axis=0)).max()
        assert step_rad_per_mm <= 0.1, f"{gt.name}: jump {step_rad_per_mm:.3f} rad per mm"
        err = np.abs(tb.achieved_width_m[t, :n] - tb.widths_m[t, :n]).max()
        assert err < 3e-3, f"{gt.name}: worst width error {err * 1e3:.2f} mm"
        assert tb.widths_m[t, 0] == pytest.approx(gt.width_min_m)
        assert tb.widths_m[t, n - 1] == pytest.approx(gt.width_max_m)
        R = tb.T_base_pcf[t, :n, :3, :3]
        assert np.allclose(R @ np.swapaxes(R, 1, 2), np.eye(3), atol=1e-9)
        # Couplings hold exactly in the table: q_full = A q_act + b.
        act = [hand.joint_names.index(j) for j in hand.actuated_joint_names]
        assert np.allclose(hand.expand(q[:, act]), q, atol=1e-9)


def test_lookup_interpolates_between_grid_points() -> None:
    hand = load_hand("dh3")
    tb = hand.tables
    assert tb is not None
    t = np.array([0, 0, 0])
    w = tb.widths_m[0, [10, 11, 10]] + np.array([0.0, 0.0, 0.0005])
    q, T = hand.lookup(t, w)
    assert np.allclose(q[0], tb.q_full[0, 10]) and np.allclose(q[1], tb.q_full[0, 11])
    assert np.allclose(q[2], 0.5 * (tb.q_full[0, 10] + tb.q_full[0, 11]))
    assert np.allclose(T[:, :3, :3] @ np.swapaxes(T[:, :3, :3], 1, 2), np.eye(3), atol=1e-9)
    assert np.allclose(T[:, 3], [0, 0, 0, 1])


def test_sphere_and_surface_queries_are_batched() -> None:
    hand = load_hand("allegro")
    q, _ = hand.lookup(np.array([0, 3]), np.array([0.06, 0.05]))
    centres, radii = hand.collision_spheres_at(q)
    assert centres.shape == (2, radii.shape[0], 3) and np.all(radii > 0)
    table_centres = hand.lookup_spheres(np.array([0, 3]), np.array([0.06, 0.05]))
    assert np.abs(table_centres - centres).max() < 1e-3
    pts, nrm, link = hand.surface_points_at(q)
    assert pts.shape == nrm.shape and pts.shape[1] == link.shape[0] > 500
    assert np.allclose(np.linalg.norm(nrm, axis=2), 1.0, atol=1e-5)
