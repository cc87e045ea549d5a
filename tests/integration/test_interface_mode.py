"""Hands and interface-mode grasp planning through the public API (HTTP and gRPC)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import httpx
import numpy as np
import pytest

from adavlg.client import AdavlgError, GraspClient, cgr_array
from services.gateway.orchestrator import load_type_priors
from tests.boxes import BOX_SIZE_M, box_cgrs, box_surface
from tests.conftest import Stack
from tests.helpers import ROOT

BUILTIN = {"parallel", "dh3", "allegro", "inspire"}


def _body(hand: str, **cgr_overrides: object) -> dict:
    points, normals = box_surface(BOX_SIZE_M, spacing_m=0.01)
    c = box_cgrs(BOX_SIZE_M, n_per_pair=5)
    cgrs = [{"contact_point_m": p.tolist(), "approach": a.tolist(), "baseline": b.tolist(),
             "width_m": float(w), "contact_probability": float(pr)}
            for p, a, b, w, pr in zip(c["p"], c["a"], c["b"], c["w"], c["prob"], strict=True)]
    cgrs[0].update(cgr_overrides)
    return {"hand": hand, "mode": "interface", "table_z_m": 0.0,
            "interface": {"object": {"points_m": points.tolist(), "normals": normals.tolist()},
                          "cgrs": cgrs}}


def test_hands_are_listed_with_grasp_types(stack: Stack) -> None:
    hands = {h["name"]: h for h in httpx.get(f"{stack.http_url}/v1/hands", timeout=30).json()}
    assert set(hands) >= BUILTIN
    assert len(hands["allegro"]["grasp_types"]) == 10
    assert len(hands["inspire"]["grasp_types"]) == 8
    assert len(hands["dh3"]["grasp_types"]) == 4
    assert hands["allegro"]["origin"] == "builtin"
    detail = httpx.get(f"{stack.http_url}/v1/hands/inspire", timeout=30).json()
    assert detail["urdf"].lstrip().startswith("<") and "grasp_types" in detail["spec_yaml"]
    types = httpx.get(f"{stack.http_url}/v1/grasp-types", timeout=30).json()
    large = next(t for t in types if t["name"] == "Large_Diameter")
    assert large["feix_id"] == 1 and large["feix_name"] == "Large Diameter"
    assert {"allegro", "inspire"} <= set(large["hands"])


def test_unknown_hand_is_404_problem(stack: Stack) -> None:
    resp = httpx.get(f"{stack.http_url}/v1/hands/robotiq9000", timeout=10)
    assert resp.status_code == 404
    assert resp.headers["content-type"] == "application/problem+json"
    resp = httpx.post(f"{stack.http_url}/v1/grasps", json=_body("robotiq9000"), timeout=30)
    assert resp.status_code == 404 and "robotiq9000" in resp.json()["detail"]


@pytest.mark.parametrize("hand", sorted(BUILTIN))
def test_interface_mode_returns_ranked_executable_grasps(stack: Stack, hand: str) -> None:
    resp = httpx.post(f"{stack.http_url}/v1/grasps", json=_body(hand), timeout=60)
    assert resp.status_code == 200, resp.text
    body = resp.json()
    # The committed decision model ranks every hand's candidates: stable (beta > 0.5) first,
    # each group by beta x the hand's measured type prior.
    assert body["ranking"] == "scorer_type_prior" and body["mode"] == "interface"
    assert body["scorer_model_version"].startswith("decision_model.pt@")  # which model ranked
    grasps = body["grasps"]
    assert grasps, body
    priors = load_type_priors()[hand]
    keys = [(g["score"] <= 0.5, -g["score"] * priors.get(g["grasp_type"], 0.5)) for g in grasps]
    assert keys == sorted(keys) and all(0 <= g["score"] <= 1 for g in grasps)
    assert all(g["contact_count"] >= 0 for g in grasps)
    for g in grasps[:10]:
        T = np.array(g["T_world_base"])
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-6)
        assert len(g["joint_positions"]) == len(g["joint_names"])
        assert -0.02 - 1e-9 <= g["depth_offset_m"] <= 0.05 + 1e-9
        # Pre-grasp is 10 cm back along the approach.
        pre = np.array(g["pregrasp_pose"]["position_m"])
        approach = np.array(g["source"]["approach"])
        np.testing.assert_allclose(T[:3, 3] - pre, 0.10 * approach, atol=1e-6)
    assert body["timings"]["stage_ms"]["mapper"] > 0


@pytest.mark.parametrize(("override", "field"), [
    ({"contact_point_m": [math.nan, 0.0, 0.05]}, "interface.cgrs[0].contact_point_m"),
    ({"approach": [0.0, 0.0, -2.0]}, "interface.cgrs[0].approach"),
    ({"baseline": [0.0, 0.0, -1.0]}, "interface.cgrs[0].baseline"),
    ({"width_m": -0.01}, "interface.cgrs[0].width_m"),
])
def test_bad_cgr_is_422_naming_the_field(stack: Stack, override: dict, field: str) -> None:
    # json.dumps writes NaN as a bare token, as many robot-side encoders do.
    resp = httpx.post(f"{stack.http_url}/v1/grasps",
                      content=json.dumps(_body("parallel", **override)).encode(),
                      headers={"content-type": "application/json"}, timeout=30)
    assert resp.status_code == 422, resp.text
    assert field in [e["field"] for e in resp.json()["errors"]]


def test_grpc_twin_plans_and_reports_field_violations(stack: Stack) -> None:
    points, normals = box_surface(BOX_SIZE_M)
    c = box_cgrs(BOX_SIZE_M)
    with GraspClient(stack.http_url, stack.grpc_target("gateway")) as client:
        res = client.plan_interface("dh3", points, cgr_array(c["p"], c["a"], c["b"], c["w"],
                                                              c["prob"]),
                                    object_normals=normals, table_z_m=0.0, max_candidates=20)
        assert 0 < len(res) <= 20
        assert res.ranking == "scorer_type_prior"
        assert res.T_world_base.shape == (len(res), 4, 4)
        assert (res.T_world_base[:, 2, 3] > 0).all()  # hand base above the table
        bad_w = c["w"].copy()
        bad_w[2] = np.nan
        with pytest.raises(AdavlgError) as err:
            client.plan_interface("dh3", points, cgr_array(c["p"], c["a"], c["b"], bad_w))
        assert err.value.status == "INVALID_ARGUMENT"
        assert "interface.cgrs[2].width_m" in [e["field"] for e in err.value.errors]


def test_data_only_hand_is_served_without_code_change(stack: Stack) -> None:
    example = ROOT / "services" / "hands" / "examples" / "leap"
    res = subprocess.run([sys.executable, "-m", "services.cli", "hands", "add",
                          str(example / "hand.urdf"), str(example / "spec.yaml")],
                         env=stack.env, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    hands = {h["name"]: h for h in httpx.get(f"{stack.http_url}/v1/hands", timeout=30).json()}
    leap = next(h for name, h in hands.items() if name not in BUILTIN)
    assert leap["origin"] == "user"
    resp = httpx.post(f"{stack.http_url}/v1/grasps", json=_body(leap["name"]), timeout=60)
    assert resp.status_code == 200, resp.text
    assert resp.json()["grasps"]
    # The scorer is hand-agnostic: it ranks a hand it was never trained on (by beta alone:
    # no type prior was measured for it).
    assert resp.json()["ranking"] == "scorer"
