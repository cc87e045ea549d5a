"""Mapper servicer shell: the table-skim knob is read from the environment and refused by name."""

from __future__ import annotations

import numpy as np
import pytest

from adavlg.codecs import to_ndarray
from adavlg.v1 import mapper_pb2
from services.mapper.server import run_map, table_skim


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
