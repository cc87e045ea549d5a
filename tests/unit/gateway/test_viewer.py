"""Gateway viewer page: offline, data round-trips, script injection, argument checks, and
(with node) the inline JavaScript parses and paints what it was given."""

from __future__ import annotations

import base64
import html
import json
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from services.gateway.viewer import _PALETTE, ViewerGrasp, _downsample_indices, viewer_html

PAYLOAD = "</script><script>alert(1)</script>"
_DATA_RE = re.compile(r'<script type="application/json" id="viewer-data">(.*?)</script>', re.S)
_JS_RE = re.compile(r"<script>(.*?)</script>", re.S)


# --- synthetic scene: a table, a box (the target, instance 2) and a cylinder (instance 3) ---

def _box_surface(rng: np.random.Generator, lo: Any, hi: Any, n: int) -> np.ndarray:
    """n points on the faces of the axis-aligned box [lo, hi]."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    pts = rng.uniform(lo, hi, size=(n, 3))
    axis = rng.integers(0, 3, n)
    side = rng.integers(0, 2, n)
    pts[np.arange(n), axis] = np.where(side == 1, hi[axis], lo[axis])
    return pts


def _frame(approach: Any, x: Any, contact: Any, back_m: float = 0.09) -> np.ndarray:
    """Hand pose whose z axis is the approach, its origin ``back_m`` behind the contact."""
    z = np.asarray(approach, float)
    xv = np.asarray(x, float)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = xv, np.cross(z, xv), z
    T[:3, 3] = np.asarray(contact, float) - back_m * z
    return T


def _fake_hand(rng: np.random.Generator, T: np.ndarray, n: int) -> np.ndarray:
    """A palm and two fingers in the hand frame (z forward), placed at T."""
    parts = [((-0.045, -0.012, 0.0), (0.045, 0.012, 0.03)),
             ((-0.045, -0.008, 0.03), (-0.03, 0.008, 0.09)),
             ((0.03, -0.008, 0.03), (0.045, 0.008, 0.09))]
    local = np.concatenate([_box_surface(rng, lo, hi, n // 3 + (i < n % 3))
                            for i, (lo, hi) in enumerate(parts)])
    return (local @ T[:3, :3].T + T[:3, 3]).astype(np.float32)


def synthetic_scene(n_table: int = 20_000, n_box: int = 4_000, n_cyl: int = 3_000,
                    n_hand: int = 3_000, n_grasps: int = 3, seed: int = 0) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    table = np.column_stack([rng.uniform(0.25, 0.95, n_table), rng.uniform(-0.35, 0.35, n_table),
                             rng.normal(0.0, 0.0005, n_table)])
    box = _box_surface(rng, (0.57, -0.05, 0.0), (0.63, 0.05, 0.12), n_box)
    ang = rng.uniform(0, 2 * np.pi, n_cyl)
    cyl = np.column_stack([0.45 + 0.035 * np.cos(ang), 0.18 + 0.035 * np.sin(ang),
                           rng.uniform(0, 0.15, n_cyl)])
    xyz = np.concatenate([table, box, cyl]).astype(np.float32)
    rgb = np.concatenate([np.tile([150, 120, 90], (n_table, 1)), np.tile([200, 40, 40], (n_box, 1)),
                          np.tile([40, 90, 200], (n_cyl, 1))])
    rgb = np.clip(rgb + rng.integers(-15, 16, rgb.shape), 0, 255).astype(np.uint8)
    ids = np.concatenate([np.zeros(n_table), np.full(n_box, 2), np.full(n_cyl, 3)]).astype(np.int32)
    poses = [  # top-down, from -y, from -x, then repeats shifted along the box
        ((0, 0, -1), (1, 0, 0), (0.6, 0.0, 0.12)),
        ((0, 1, 0), (0, 0, 1), (0.6, -0.05, 0.06)),
        ((1, 0, 0), (0, 0, 1), (0.57, 0.0, 0.06)),
    ]
    grasps = []
    for i in range(n_grasps):
        approach, x, contact = poses[i % len(poses)]
        contact = np.asarray(contact, float) - np.array([0.0, 0.0, 0.01 * (i // len(poses))])
        T = _frame(approach, x, contact)
        grasps.append(ViewerGrasp(rank=i + 1, grasp_type=("power", "precision", "lateral")[i % 3],
                                  score=round(0.9 - 0.1 * i, 4), contact_count=3 + i % 2,
                                  hand_points_m=_fake_hand(rng, T, n_hand), T_world_hand=T,
                                  contact_point_m=contact, approach=np.asarray(approach, float)))
    return {"xyz": xyz, "rgb": rgb, "ids": ids, "grasps": grasps}


def _render(s: dict[str, Any], **kw: Any) -> str:
    args: dict[str, Any] = {"title": "plan", "scene_xyz_m": s["xyz"], "scene_rgb": s["rgb"],
                            "scene_instance_ids": s["ids"], "target_ids": [2],
                            "grasps": s["grasps"], "facts": {"hand": "dh3", "mode": "interface"}}
    args.update(kw)
    return viewer_html(**args)


def _data_text(page: str) -> str:
    blocks = _DATA_RE.findall(page)
    assert len(blocks) == 1
    return blocks[0]


def _decode(page: str) -> dict[str, Any]:
    """The page's embedded data with every base64 array decoded (little-endian)."""
    data = json.loads(_data_text(page))
    sc = data["scene"]
    sc["xyz"] = np.frombuffer(base64.b64decode(sc["xyz"]), "<f4").reshape(-1, 3)
    for key in ("rgb", "kind"):
        if sc[key] is not None:
            sc[key] = np.frombuffer(base64.b64decode(sc[key]), "u1")
    if sc["rgb"] is not None:
        sc["rgb"] = sc["rgb"].reshape(-1, 3)
    for g in data["grasps"]:
        g["pts"] = np.frombuffer(base64.b64decode(g["pts"]), "<f4").reshape(-1, 3)
    return data


@pytest.fixture(scope="module")
def scene() -> dict[str, Any]:
    return synthetic_scene()


# --- tests ----------------------------------------------------------------------------------

def test_page_is_offline(scene: dict[str, Any]) -> None:
    page = _render(scene)
    low = page.lower()
    for needle in ("http://", "https://", "<script src", "<link", "@import", "url(", "fetch("):
        assert needle not in low, needle
    assert re.search(r"\bsrc\s*=", low) is None
    assert "default-src 'none'" in page  # the CSP forbids any fetch


def test_embedded_arrays_decode_back_to_the_inputs(scene: dict[str, Any]) -> None:
    shuffled = [scene["grasps"][2], scene["grasps"][0], scene["grasps"][1]]
    data = _decode(_render(scene, grasps=shuffled))
    sc = data["scene"]
    assert sc["n"] == len(scene["xyz"])
    np.testing.assert_array_equal(sc["xyz"], scene["xyz"])
    np.testing.assert_array_equal(sc["rgb"], scene["rgb"])
    expected_kind = np.where(scene["ids"] == 0, 1, np.where(scene["ids"] == 2, 3, 2))
    np.testing.assert_array_equal(sc["kind"], expected_kind)
    # Ordered by rank whatever the caller's order; best is green.
    assert [g["rank"] for g in data["grasps"]] == [1, 2, 3]
    assert data["grasps"][0]["color"] == list(_PALETTE[0]) == [46, 204, 64]
    assert len({tuple(g["color"]) for g in data["grasps"]}) == 3
    for got, want in zip(data["grasps"], scene["grasps"], strict=True):
        np.testing.assert_array_equal(got["pts"], want.hand_points_m)
        np.testing.assert_allclose(np.reshape(got["T"], (4, 4)), want.T_world_hand)
        np.testing.assert_allclose(got["contact"], want.contact_point_m)
        np.testing.assert_allclose(got["approach"], want.approach)
        assert (got["type"], got["score"], got["contacts"]) == (
            want.grasp_type, want.score, want.contact_count)
    # The initial view orbits the target's centroid.
    np.testing.assert_allclose(data["view"]["center"],
                               scene["xyz"][scene["ids"] == 2].astype(np.float64).mean(axis=0),
                               atol=1e-9)


def test_non_finite_points_are_dropped_with_their_colour_and_id() -> None:
    xyz = np.array([[0, 0, 0], [np.nan, 0, 0], [1, 1, 1], [0, np.inf, 0]], np.float32)
    rgb = np.array([[1, 2, 3], [4, 5, 6], [7, 8, 9], [10, 11, 12]], np.uint8)
    ids = np.array([0, 2, 2, 2], np.int32)
    hand = np.array([[0, 0, 0], [np.nan, 1, 1], [0.1, 0.1, 0.1]], np.float32)
    g = ViewerGrasp(1, "power", 0.5, 3, hand, np.eye(4), np.zeros(3), np.array([0, 0, 2.0]))
    data = _decode(viewer_html(title="t", scene_xyz_m=xyz, scene_rgb=rgb, scene_instance_ids=ids,
                               target_ids=[2], grasps=[g], facts={}))
    np.testing.assert_array_equal(data["scene"]["xyz"], xyz[[0, 2]])
    np.testing.assert_array_equal(data["scene"]["rgb"], rgb[[0, 2]])
    np.testing.assert_array_equal(data["scene"]["kind"], [1, 3])
    np.testing.assert_array_equal(data["grasps"][0]["pts"], hand[[0, 2]])
    assert data["grasps"][0]["approach"] == [0.0, 0.0, 1.0]  # normalised


def test_downsampling_keeps_every_target_point_and_is_deterministic(
        scene: dict[str, Any]) -> None:
    budget = 6_000
    page = _render(scene, max_scene_points=budget)
    assert page == _render(scene, max_scene_points=budget)
    sc = _decode(page)["scene"]
    assert sc["n"] == len(sc["xyz"]) == budget
    # Every drawn point is an input point with its own colour (rows are unique here).
    index = {row.tobytes(): i for i, row in enumerate(scene["xyz"])}
    rows = np.array([index[r.tobytes()] for r in sc["xyz"]])
    np.testing.assert_array_equal(sc["rgb"], scene["rgb"][rows])
    target_rows = np.flatnonzero(scene["ids"] == 2)
    assert set(target_rows) <= set(rows)
    assert (sc["kind"] == 3).sum() == len(target_rows)
    # The rest are spread over the whole scene, not just its first points.
    others = rows[scene["ids"][rows] != 2]
    assert (scene["ids"][others] == 3).any() and (scene["ids"][others] == 0).any()


def test_downsampling_spreads_targets_when_they_exceed_the_budget() -> None:
    is_target = np.zeros(1000, bool)
    is_target[100:700] = True
    keep = _downsample_indices(is_target, 200)
    assert len(keep) == len(set(keep)) == 200 and is_target[keep].all()
    assert keep.min() < 120 and keep.max() > 680
    assert np.array_equal(_downsample_indices(is_target, 0), [])
    assert np.array_equal(_downsample_indices(is_target, 5000), np.arange(1000))


def test_script_injection_is_neutralised(scene: dict[str, Any]) -> None:
    g = scene["grasps"][0]
    evil = ViewerGrasp(g.rank, PAYLOAD, g.score, g.contact_count, g.hand_points_m,
                       g.T_world_hand, g.contact_point_m, g.approach)
    page = _render(scene, title=PAYLOAD, grasps=[evil],
                   facts={"hand": PAYLOAD, PAYLOAD: "key too", "empty_reason": "<b>&</b>"})
    assert PAYLOAD not in page
    assert "<script>alert" not in page
    assert page.count("<script") == 2 and page.count("</script>") == 2
    # Shown escaped in the HTML, and carried intact in the data.
    assert page.count(html.escape(PAYLOAD)) >= 5  # <title>, <h1>, legend, fact key and value
    assert "&lt;b&gt;&amp;&lt;/b&gt;" in page
    data = json.loads(_data_text(page))
    assert data["grasps"][0]["type"] == PAYLOAD
    assert "<" not in _data_text(page)


@pytest.mark.parametrize(("change", "name"), [
    ({"scene_xyz_m": np.zeros((5, 2), np.float32)}, "scene_xyz_m"),
    ({"scene_xyz_m": np.zeros(6, np.float32)}, "scene_xyz_m"),
    ({"scene_xyz_m": np.array([["a", "b", "c"]])}, "scene_xyz_m"),
    ({"scene_rgb": np.zeros((4, 3), np.uint8)}, "scene_rgb"),
    ({"scene_rgb": np.zeros((10, 3), np.float32)}, "scene_rgb"),
    ({"scene_instance_ids": np.zeros((10, 1), np.int32)}, "scene_instance_ids"),
    ({"scene_instance_ids": np.zeros(10, np.float32)}, "scene_instance_ids"),
    ({"target_ids": [1.5]}, "target_ids[0]"),
    ({"max_scene_points": -1}, "max_scene_points"),
    ({"hand_points_m": np.zeros((5, 2), np.float32)}, "grasps[0].hand_points_m"),
    ({"T_world_hand": np.eye(3)}, "grasps[0].T_world_hand"),
    ({"contact_point_m": np.array([0.0, np.nan, 0.0])}, "grasps[0].contact_point_m"),
    ({"approach": np.zeros(2)}, "grasps[0].approach"),
    ({"score": float("nan")}, "grasps[0].score"),
])
def test_bad_argument_is_named(change: dict[str, Any], name: str) -> None:
    g = {"rank": 1, "grasp_type": "power", "score": 0.5, "contact_count": 3,
         "hand_points_m": np.zeros((4, 3), np.float32), "T_world_hand": np.eye(4),
         "contact_point_m": np.zeros(3), "approach": np.array([0.0, 0.0, 1.0])}
    args: dict[str, Any] = {"title": "t", "scene_xyz_m": np.zeros((10, 3), np.float32),
                            "scene_rgb": np.zeros((10, 3), np.uint8),
                            "scene_instance_ids": np.zeros(10, np.int32), "target_ids": [1],
                            "facts": {}}
    for key, value in change.items():
        (g if key in g else args)[key] = value
    with pytest.raises(ValueError, match=re.escape(name) + ":"):
        viewer_html(grasps=[ViewerGrasp(**g)], **args)


def test_rgb_shape_message_says_what_was_expected() -> None:
    with pytest.raises(ValueError, match=r"scene_rgb: expected shape \[N, 3\] with N=3, got"):
        viewer_html(title="t", scene_xyz_m=np.zeros((3, 3), np.float32),
                    scene_rgb=np.zeros((2, 3), np.uint8), scene_instance_ids=None,
                    target_ids=[], grasps=[], facts={})


def test_empty_scene_and_no_grasps_render_the_facts() -> None:
    page = viewer_html(title="empty plan", scene_xyz_m=np.zeros((0, 3), np.float32),
                       scene_rgb=None, scene_instance_ids=None, target_ids=[3], grasps=[],
                       facts={"hand": "dh3", "why no grasps": "no points on target 3"})
    data = _decode(page)
    assert data["scene"]["n"] == 0 and len(data["scene"]["xyz"]) == 0
    assert data["scene"]["rgb"] is None and data["scene"]["kind"] is None
    assert data["grasps"] == []
    assert "No grasps: no points on target 3" in page
    assert "<th>why no grasps</th><td>no points on target 3</td>" in page
    assert np.isfinite(data["view"]["radius"]) and data["view"]["radius"] > 0


def test_legend_lists_every_grasp_and_checks_the_best_three() -> None:
    s = synthetic_scene(n_table=500, n_box=200, n_cyl=100, n_hand=60, n_grasps=5)
    page = _render(s, grasps=list(reversed(s["grasps"])))
    boxes = re.findall(r'<input type="checkbox" data-grasp="(\d)"( checked)?', page)
    assert [(int(i), bool(c)) for i, c in boxes] == [(0, True), (1, True), (2, True),
                                                     (3, False), (4, False)]
    ranks = re.findall(r'class="sw"[^>]*></span>(\d+)</td>', page)
    assert ranks == ["1", "2", "3", "4", "5"]
    assert ">0.900<" in page and ">0.500<" in page  # scores with 3 decimals
    assert 'id="show-all"' in page and 'id="reset-view"' in page


def test_page_size_stays_well_under_two_megabytes() -> None:
    s = synthetic_scene(n_table=40_000, n_box=8_000, n_cyl=4_000, n_hand=3_000, n_grasps=5)
    page = _render(s)
    assert _decode(page)["scene"]["n"] == 40_000
    assert len(page.encode()) < 1_600_000


# --- the inline JavaScript, run by node when it is there -------------------------------------

_NODE = shutil.which("node")
needs_node = pytest.mark.skipif(_NODE is None, reason="node is not on PATH")

# A minimal DOM: enough for the page's script to build its buffers, wire its controls and
# paint frames into an ImageData the harness then inspects.
_HARNESS = r"""
const fs = require('fs');
const [dataPath, jsPath] = process.argv.slice(2);
const frames = [];
let image = null;
const strokes = {n: 0, bad: 0};
const ctx = new Proxy({}, {
  get(t, k) {
    if (k in t) return t[k];
    if (k === 'createImageData') return (w, h) => ({width: w, height: h,
                                                    data: new Uint8ClampedArray(w * h * 4)});
    if (k === 'putImageData') return (im) => { image = im; };
    if (k === 'moveTo' || k === 'lineTo' || k === 'arc') {
      return (...xy) => { strokes.n++; if (!xy.every(Number.isFinite)) strokes.bad++; };
    }
    return () => {};
  },
  set(t, k, v) { t[k] = v; return true; },
});
function node(extra) {
  return Object.assign({listeners: {}, attrs: {}, checked: true,
    classList: {add() {}, remove() {}},
    addEventListener(type, fn) { this.listeners[type] = fn; },
    getAttribute(k) { return this.attrs[k]; }}, extra);
}
const text = fs.readFileSync(dataPath, 'utf8');
const nGrasps = JSON.parse(text).grasps.length;
const boxes = [...Array(nGrasps).keys()].map(k => node({attrs: {'data-grasp': String(k)},
                                                        checked: k < 3}));
const canvas = node({getContext: () => ctx, setPointerCapture() {},
                     getBoundingClientRect: () => ({width: 200, height: 150})});
const els = {'viewer-data': {textContent: text}, view: canvas};
for (const id of ['show-best', 'show-all', 'show-none', 'reset-view', 'show-scene',
                  'highlight']) els[id] = node({});
globalThis.document = {getElementById: id => els[id] || null,
                       querySelectorAll: () => boxes};
const winListeners = {};
globalThis.window = {devicePixelRatio: 1,
                     requestAnimationFrame(fn) { frames.push(fn); },
                     addEventListener(type, fn) { winListeners[type] = fn; }};
function flush() { const n = frames.length; while (frames.length) frames.shift()(); return n; }
function painted() {
  const d = image.data;
  let n = 0, green = 0;
  for (let i = 0; i < d.length; i += 4) {
    if (d[i] === 21 && d[i + 1] === 23 && d[i + 2] === 28) continue;
    n++;
    if (d[i + 1] > d[i] && d[i + 1] > d[i + 2]) green++;
  }
  return {n, green};
}
const ev = (o) => Object.assign({preventDefault() {}, pointerId: 1, button: 0,
                                 shiftKey: false, deltaMode: 0}, o);
new Function(fs.readFileSync(jsPath, 'utf8'))();
const out = {};
out.firstFrames = flush();
out.idleFrames = flush();
out.strokes = Object.assign({}, strokes);
out.all = painted();
canvas.listeners.pointerdown(ev({clientX: 10, clientY: 10}));
for (let i = 1; i <= 3; i++) canvas.listeners.pointermove(ev({clientX: 10 + 5 * i, clientY: 10}));
out.dragFrames = flush();
canvas.listeners.pointerup(ev({}));
canvas.listeners.wheel(ev({deltaY: -200}));
out.wheelFrames = flush();
els['reset-view'].listeners.click();
flush();
els['show-scene'].listeners.change({target: {checked: false}});
els['show-best'].listeners.click && els['show-best'].listeners.click();
boxes.slice(1).forEach(b => { b.checked = false; b.listeners.change(); });
flush();
out.bestOnly = painted();
els['show-none'].listeners.click();
flush();
out.nothing = painted();
process.stdout.write(JSON.stringify(out));
"""


def _inline_js(page: str) -> str:
    scripts = _JS_RE.findall(page)
    assert len(scripts) == 1
    return scripts[0]


@needs_node
def test_inline_script_parses(tmp_path: Path, scene: dict[str, Any]) -> None:
    for page in (_render(scene), viewer_html(
            title="e", scene_xyz_m=np.zeros((0, 3), np.float32), scene_rgb=None,
            scene_instance_ids=None, target_ids=[], grasps=[], facts={})):
        js = tmp_path / "viewer.js"
        js.write_text(_inline_js(page))
        proc = subprocess.run([_NODE, "--check", str(js)], capture_output=True, text=True,
                              timeout=60, check=False)
        assert proc.returncode == 0, proc.stderr


def _run_in_node(tmp_path: Path, page: str) -> dict[str, Any]:
    (tmp_path / "data.json").write_text(_data_text(page))
    (tmp_path / "page.js").write_text(_inline_js(page))
    (tmp_path / "harness.js").write_text(_HARNESS)
    proc = subprocess.run([_NODE, str(tmp_path / "harness.js"), str(tmp_path / "data.json"),
                           str(tmp_path / "page.js")], capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


@needs_node
def test_inline_script_paints_scene_and_hands_only_when_asked(
        tmp_path: Path, scene: dict[str, Any]) -> None:
    out = _run_in_node(tmp_path, _render(scene))
    assert out["firstFrames"] == 1 and out["idleFrames"] == 0  # no redraw without a change
    assert out["dragFrames"] == 1 and out["wheelFrames"] == 1  # changes coalesce per frame
    assert out["all"]["n"] > 2_000  # the 200x150 view is well covered
    # Approach arrows, frame triads, contact marks and the axes gizmo, all at finite places.
    assert out["strokes"]["n"] > 3 * 10 and out["strokes"]["bad"] == 0
    # Scene hidden, only the best grasp shown: what is painted is its (shaded) green hand.
    assert out["bestOnly"]["n"] > 50
    assert out["bestOnly"]["green"] == out["bestOnly"]["n"]
    assert out["nothing"]["n"] == 0


@needs_node
def test_inline_script_runs_on_an_empty_page(tmp_path: Path) -> None:
    page = viewer_html(title="e", scene_xyz_m=np.zeros((0, 3), np.float32), scene_rgb=None,
                       scene_instance_ids=None, target_ids=[], grasps=[], facts={"a": "b"})
    out = _run_in_node(tmp_path, page)
    assert out["firstFrames"] == 1 and out["all"]["n"] == 0


# --- in a real browser, when one is installed (e.g. Debian's chromium) ---------------------
_CHROMIUM = next((p for p in map(shutil.which, ("chromium", "chromium-browser",
                                                "google-chrome")) if p), None)


@pytest.mark.skipif(_CHROMIUM is None, reason="no headless browser installed")
def test_a_real_browser_draws_the_scene_and_the_best_grasp(tmp_path: Path,
                                                           scene: dict[str, Any]) -> None:
    from PIL import Image

    page = tmp_path / "plan.html"
    page.write_text(_render(scene))
    shot = tmp_path / "shot.png"
    subprocess.run([_CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                    "--hide-scrollbars", "--window-size=1200,700", "--virtual-time-budget=3000",
                    f"--screenshot={shot}", page.as_uri()],
                   capture_output=True, timeout=120, check=True)
    px = np.asarray(Image.open(shot).convert("RGB"), np.int32)[:, 380:]  # the canvas side
    background = px[5, -5]
    drawn = np.abs(px - background).sum(axis=2) > 60
    assert drawn.mean() > 0.05  # the scene is painted, not a blank canvas
    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    green = (g > 150) & (g > r + 60) & (g > b + 60)  # rank 1's colour (46, 204, 64), shaded
    assert green.sum() > 200
