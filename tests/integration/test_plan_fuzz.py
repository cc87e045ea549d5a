"""Property-based planning: interface-mode requests of random (often odd) geometry go through
the whole base policy (mapper, scorer, ranking). Whatever they hold, the gateway answers 200
with executable grasps or a 4xx naming the field, never a 5xx or a malformed grasp."""

from __future__ import annotations

from typing import Any

import httpx
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.conftest import Stack

HANDS = ("parallel", "dh3", "allegro", "inspire")
GRASP_TYPES = ("Large_Diameter", "Prismatic_2_Finger", "Tripod", "pose1", "No_Such_Type")
EXAMPLES = 60


def _unit(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@st.composite
def interface_bodies(draw: st.DrawFn) -> dict[str, Any]:
    """A plan request whose object and CGRs come from a seeded generator: a cloud of one to
    400 points (a flat patch, a line, a blob or one point repeated), CGRs on it or off it,
    widths from zero to beyond any hand, any constraint combination."""
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    n = draw(st.sampled_from([1, 2, 3, 50, 400]))
    size_m = draw(st.sampled_from([0.0, 0.002, 0.05, 0.3]))
    shape = draw(st.sampled_from(["blob", "flat", "line"]))
    centre = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(0, 0.5)])
    points = rng.uniform(-0.5, 0.5, (n, 3)) * size_m
    if shape == "flat":
        points[:, 2] = 0.0
    elif shape == "line":
        points[:, 1:] = 0.0
    points += centre
    obj: dict[str, Any] = {"points_m": points.tolist()}
    if draw(st.booleans()):
        obj["normals"] = _unit(rng, n).tolist()
    k = draw(st.sampled_from([1, 5, 40]))
    # Mostly on the cloud; sometimes beyond the 2 cm the gateway accepts.
    contacts = points[rng.integers(0, n, k)] + rng.normal(0, draw(st.sampled_from(
        [0.0, 0.0, 0.003, 0.05])), (k, 3))
    approach = _unit(rng, k)
    baseline = np.cross(approach, _unit(rng, k))
    baseline /= np.linalg.norm(baseline, axis=1, keepdims=True)
    widths = rng.uniform(0, draw(st.sampled_from([0.01, 0.1, 0.4])), k)
    cgrs = [{"contact_point_m": c.tolist(), "approach": a.tolist(), "baseline": b.tolist(),
             "width_m": float(w), "contact_probability": float(rng.uniform())}
            for c, a, b, w in zip(contacts, approach, baseline, widths, strict=True)]
    body: dict[str, Any] = {"hand": draw(st.sampled_from(HANDS)), "mode": "interface",
                            "interface": {"object": obj, "cgrs": cgrs}}
    if draw(st.booleans()):
        body["table_z_m"] = float(points[:, 2].min() - draw(st.sampled_from([0.0, 0.01])))
    if draw(st.booleans()):
        body["scene_points_m"] = (points + rng.normal(0, 0.01, points.shape)).tolist()
    constraints: dict[str, Any] = {}
    if draw(st.booleans()):
        constraints["grasp_types"] = draw(st.lists(st.sampled_from(GRASP_TYPES), max_size=2,
                                                   unique=True))
    if draw(st.booleans()):
        constraints["max_candidates"] = draw(st.sampled_from([0, 1, 7, 100]))
    if draw(st.booleans()):
        constraints["approach_cone_axis"] = [0.0, 0.0, -1.0]
        constraints["max_approach_angle_deg"] = draw(st.sampled_from([30.0, 90.0, 180.0]))
    if draw(st.booleans()):
        constraints["min_width_m"], constraints["max_width_m"] = 0.02, 0.08
    if constraints:
        body["constraints"] = constraints
    return body


def _check_answer(body: dict[str, Any], resp: httpx.Response) -> None:
    assert resp.status_code < 500, resp.text
    if resp.status_code != 200:
        assert resp.status_code in (404, 422), resp.text
        assert resp.headers["content-type"] == "application/problem+json"
        problem = resp.json()
        assert problem["detail"] and problem["request_id"]
        if resp.status_code == 422:
            assert problem["errors"] and all(e["field"] for e in problem["errors"]), problem
        return
    plan = resp.json()
    wanted = body.get("constraints", {}).get("max_candidates") or 64
    assert len(plan["grasps"]) <= wanted
    assert plan["grasps"] or plan["empty_reason"]
    for g in plan["grasps"]:
        assert g["hand"] == body["hand"] and 0.0 <= g["score"] <= 1.0
        T = np.array(g["T_world_base"])
        assert np.isfinite(T).all()
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-5)
        assert len(g["joint_positions"]) == len(g["joint_names"])
        assert np.isfinite(g["joint_positions"]).all()
        allowed = body.get("constraints", {}).get("grasp_types")
        if allowed:
            assert g["grasp_type"] in allowed


def test_random_interfaces_get_grasps_or_a_named_refusal(stack: Stack) -> None:
    with httpx.Client(base_url=stack.http_url, timeout=60) as http:

        @given(body=interface_bodies())
        @settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                  suppress_health_check=list(HealthCheck))
        def plan(body: dict[str, Any]) -> None:
            _check_answer(body, http.post("/v1/grasps", json=body))

        plan()
