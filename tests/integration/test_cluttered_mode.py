"""Cluttered mode end to end: rendered views -> gateway -> perception -> mapper -> grasps."""

from __future__ import annotations

import base64
import io
import json

import httpx
import numpy as np
import pytest
from PIL import Image

from adavlg.client import GraspClient
from sim_harness.cameras import Frame, render
from sim_harness.loop import ORACLE_GT_CLOUD, run_clutter_bench, views_from_frames
from sim_harness.scenes import generate_scene, load_scene_world
from tests.conftest import Stack

OBJECT_IDS: list[int] = []  # body ids of the fixture scene's objects (evaluation only)


@pytest.fixture(scope="module")
def frames() -> list[Frame]:
    scene = generate_scene("validation", "loose", 10_201)
    world = load_scene_world(scene)
    try:
        frames = [render(world.client_id, c) for c in scene.cameras]
        global OBJECT_IDS
        OBJECT_IDS = list(world.object_ids)
        return frames
    finally:
        world.close()


def _packed(arr: np.ndarray) -> dict:
    return {"dtype": str(arr.dtype), "shape": list(arr.shape),
            "data_b64": base64.b64encode(np.ascontiguousarray(arr).tobytes()).decode()}


def _view_json(f: Frame, depth: np.ndarray | None = None, orientation=None) -> dict:
    T = f.camera.T_world_camera
    from adavlg.codecs import matrix_to_quat_xyzw

    k = f.camera.intrinsics
    return {"camera_id": f.camera.name, "rgb": _packed(f.rgb),
            "depth": _packed((f.depth_m if depth is None else depth).astype(np.float32)),
            "intrinsics": {"fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy, "width": k.width,
                           "height": k.height},
            "camera_to_world": {"position_m": T[:3, 3].tolist(), "orientation_xyzw":
                                orientation or matrix_to_quat_xyzw(T[:3, :3]).tolist()}}


def test_cluttered_json_returns_grasps_with_stage_timings(stack: Stack,
                                                          frames: list[Frame]) -> None:
    body = {"hand": "parallel", "mode": "cluttered", "views": [_view_json(f) for f in frames]}
    resp = httpx.post(f"{stack.http_url}/v1/grasps", json=body, timeout=60)
    assert resp.status_code == 200, resp.text
    out = resp.json()
    assert out["grasps"] and out["scene_id"] and out["mode"] == "cluttered"
    stages = out["timings"]["stage_ms"]
    assert {"perception", "mapper", "perception.fusion", "perception.cgrs"} <= set(stages)


def test_cluttered_multipart_png_and_npy(stack: Stack, frames: list[Frame]) -> None:
    views, files = [], {}
    for i, f in enumerate(frames):
        v = _view_json(f)
        del v["rgb"], v["depth"]
        views.append(v)
        png = io.BytesIO()
        Image.fromarray(f.rgb).save(png, format="PNG")
        npy = io.BytesIO()
        np.save(npy, (f.depth_m * 1000).astype(np.uint16))  # millimetres
        files[f"color_{i}"] = (f"c{i}.png", png.getvalue(), "image/png")
        files[f"depth_{i}"] = (f"d{i}.npy", npy.getvalue(), "application/octet-stream")
    resp = httpx.post(f"{stack.http_url}/v1/grasps", timeout=60, files=files, data={
        "request": json.dumps({"hand": "dh3", "mode": "cluttered", "views": views})})
    assert resp.status_code == 200, resp.text
    assert resp.json()["grasps"]


def test_target_by_pixel_restricts_grasps_to_that_object(stack: Stack,
                                                         frames: list[Frame]) -> None:
    top = frames[-1]  # top-down camera
    obj = OBJECT_IDS[0]
    pix = np.argwhere(top.body_id == obj)
    v, u = pix[np.argmin(np.linalg.norm(pix - pix.mean(axis=0), axis=1))]
    with GraspClient(stack.http_url, stack.grpc_target("gateway")) as client:
        res = client.plan(views_from_frames(frames), "parallel",
                          target_pixel=(len(frames) - 1, int(u), int(v)))
    assert res.target_instance_id > 0
    assert {g.source.instance_id for g in res.grasps} <= {res.target_instance_id}


@pytest.mark.parametrize("case", ["depth_size", "non_rigid", "all_zero"])
def test_bad_views_are_422_naming_the_field(stack: Stack, frames: list[Frame], case: str) -> None:
    f = frames[0]
    if case == "depth_size":
        view, field = _view_json(f, depth=f.depth_m[:-10]), "views[0].depth.shape"
    elif case == "non_rigid":
        view, field = _view_json(f, orientation=[0.5, 0.5, 0.5, 0.9]), \
            "views[0].camera_to_world.orientation"
    else:
        view, field = _view_json(f, depth=np.zeros_like(f.depth_m)), "views[0].depth"
    resp = httpx.post(f"{stack.http_url}/v1/grasps", json={
        "hand": "parallel", "mode": "cluttered", "views": [view]}, timeout=60)
    assert resp.status_code == 422, resp.text
    assert field in [e["field"] for e in resp.json()["errors"]]


def test_empty_workspace_is_an_empty_result_with_a_reason(stack: Stack,
                                                          frames: list[Frame]) -> None:
    resp = httpx.post(f"{stack.http_url}/v1/grasps", json={
        "hand": "parallel", "mode": "cluttered", "views": [_view_json(f) for f in frames],
        "workspace": {"min_m": [5, 5, 5], "max_m": [6, 6, 6]}}, timeout=60)
    assert resp.status_code == 200, resp.text
    assert resp.json()["grasps"] == [] and resp.json()["empty_reason"]


def test_bench_clutter_runs_end_to_end(stack: Stack, tmp_path) -> None:
    with GraspClient(stack.http_url, stack.grpc_target("gateway"), timeout_s=120) as client:
        summary, records = run_clutter_bench(client, "parallel", "validation", "loose", 2,
                                             10_300, records_path=tmp_path / "t.jsonl")
        assert summary["trials"] == 2 and summary["oracle"] == []
        assert all(r.outcome in {"success", "no_candidate", "initial_collision", "dropped",
                                 "no_contact"} for r in records)
        # A rerun resumes from the records; trials of another scorer model, or of a stack set
        # otherwise, are not reused. Records without settings had the old defaults.
        path = tmp_path / "t.jsonl"
        again, _ = run_clutter_bench(client, "parallel", "validation", "loose", 2, 10_300,
                                     records_path=path, settings={"segmentation": "euclidean"})
        assert again == summary and len(path.read_text().splitlines()) == 2
        run_clutter_bench(client, "parallel", "validation", "loose", 2, 10_300,
                          records_path=path, scorer_weights="retrained.pt@0123456789ab")
        assert len(path.read_text().splitlines()) == 4
        run_clutter_bench(client, "parallel", "validation", "loose", 2, 10_300,
                          records_path=path, settings={"segmentation": "crease"})
        assert len(path.read_text().splitlines()) == 6
        oracle, _ = run_clutter_bench(client, "parallel", "validation", "loose", 1, 10_300,
                                      mode="oracle_interface")
        assert ORACLE_GT_CLOUD in oracle["oracle"]


def test_sim_cli_makes_a_scene_and_executes_a_planned_grasp(stack: Stack, tmp_path) -> None:
    import subprocess
    import sys

    from sim_harness.scenes import Scene
    from tests.helpers import ROOT

    out = tmp_path / "scene"
    run = subprocess.run([sys.executable, "-m", "services.cli", "sim", "scene", "--split",
                          "validation", "--level", "loose", "--seed", "10205", "--out", str(out)],
                         env=stack.env, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    cams = json.loads((out / "cameras.json").read_text())["cameras"]
    assert len(cams) == 5 and (out / f"{cams[0]['name']}_depth.npy").exists()
    scene = Scene.load(out / "scene.json")
    world = load_scene_world(scene)
    try:
        frames = [render(world.client_id, c) for c in scene.cameras]
    finally:
        world.close()
    body = {"hand": "parallel", "mode": "cluttered", "views": [_view_json(f) for f in frames]}
    resp = httpx.post(f"{stack.http_url}/v1/grasps", json=body, timeout=60)
    assert resp.status_code == 200 and resp.json()["grasps"]
    (tmp_path / "grasp.json").write_text(resp.text)
    run = subprocess.run([sys.executable, "-m", "services.cli", "sim", "execute", "--scene",
                          str(out / "scene.json"), "--grasp", str(tmp_path / "grasp.json")],
                         env=stack.env, cwd=ROOT, capture_output=True, text=True, timeout=120)
    result = json.loads(run.stdout)
    assert result["outcome"] in {"success", "dropped", "no_contact", "initial_collision"}
    assert run.returncode == (0 if result["outcome"] == "success" else 1)
