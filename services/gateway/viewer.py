"""One self-contained HTML page that shows a grasp-planning result in 3-D, fully offline.

The page needs no network and no library: the scene and the hands are embedded as base64
little-endian arrays in a JSON block and drawn by vanilla JavaScript on a 2-D canvas
(perspective camera, points painted far to near). It works opened from disk, and its
Content-Security-Policy forbids every fetch, so nothing it shows can leak or go stale.
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

# Rank colours, best first: best is green; the rest stay apart from each other and from the
# target tint (warm orange) and the grey scene. Cycled past the last.
_PALETTE: tuple[tuple[int, int, int], ...] = (
    (46, 204, 64), (0, 145, 255), (230, 60, 200), (255, 220, 0), (0, 215, 215),
    (250, 90, 60), (150, 110, 255), (160, 230, 120), (255, 150, 200), (190, 140, 70),
)
_DEFAULT_VISIBLE = 3  # grasps shown when the page opens; the legend shows the others
_MIN_RADIUS_M = 0.05  # the initial view never zooms closer than a 5 cm sphere


@dataclass(frozen=True)
class ViewerGrasp:
    rank: int                  # 1 = best
    grasp_type: str
    score: float               # beta in [0,1] or CGR probability
    contact_count: int
    # float32 [P, 3], world frame, metres: the hand's surface drawn at its pose
    hand_points_m: np.ndarray
    T_world_hand: np.ndarray   # float64 [4, 4], hand base pose in world frame
    contact_point_m: np.ndarray  # [3], world
    approach: np.ndarray       # [3] unit, world (direction the hand moves toward the object)


def viewer_html(*, title: str, scene_xyz_m: np.ndarray, scene_rgb: np.ndarray | None,
                scene_instance_ids: np.ndarray | None, target_ids: Sequence[int],
                grasps: Sequence[ViewerGrasp], facts: Mapping[str, str],
                max_scene_points: int = 40_000) -> str:
    """The viewer page: the scene (target instances highlighted, downsampled to at most
    ``max_scene_points``, targets kept first), each grasp's hand in its rank's colour with
    its approach and frame, a legend to show or hide grasps, and ``facts`` in a side panel.

    Raises ValueError naming the argument when a shape, dtype or value is wrong.
    """
    if not isinstance(title, str):
        raise ValueError(f"title: expected str, got {type(title).__name__}")
    if isinstance(max_scene_points, bool) or not isinstance(max_scene_points, int | np.integer):
        raise ValueError(f"max_scene_points: expected int, got {type(max_scene_points).__name__}")
    if max_scene_points < 0:
        raise ValueError(f"max_scene_points: expected >= 0, got {max_scene_points}")
    xyz, rgb, ids = _checked_scene(scene_xyz_m, scene_rgb, scene_instance_ids)
    targets = _checked_ids(target_ids)
    checked = sorted((_checked_grasp(g, i) for i, g in enumerate(grasps)),
                     key=lambda g: g["rank"])  # stable: equal ranks keep the caller's order
    fact_items = _checked_facts(facts)

    is_target = (np.isin(ids, np.fromiter(targets, np.int64, len(targets)))
                 if ids is not None and targets else np.zeros(len(xyz), bool))
    keep = _downsample_indices(is_target, int(max_scene_points))
    xyz, is_target = xyz[keep], is_target[keep]
    rgb = rgb[keep] if rgb is not None else None
    ids = ids[keep] if ids is not None else None

    data = {
        "scene": {"n": len(xyz), "xyz": _b64(xyz, "<f4"),
                  "rgb": None if rgb is None else _b64(rgb, "u1"),
                  "kind": None if ids is None else _b64(_kinds(ids, is_target), "u1")},
        "grasps": [{k: v for k, v in g.items() if k != "points"}
                   | {"pts": _b64(g["points"], "<f4"), "color": list(_colour(i))}
                   for i, g in enumerate(checked)],
        "visible": _DEFAULT_VISIBLE,
        "view": _initial_view(xyz, is_target, checked),
    }
    return _page(title, data, checked, fact_items, _counts(scene_xyz_m, xyz, is_target))


def _downsample_indices(is_target: np.ndarray, budget: int) -> np.ndarray:
    """Sorted indices of at most ``budget`` points: every target point when they fit (then
    the others evenly spread), else targets evenly spread. Fixed stride, so deterministic."""
    n = len(is_target)
    if n <= budget:
        return np.arange(n)
    tgt, rest = np.flatnonzero(is_target), np.flatnonzero(~is_target)
    if len(tgt) >= budget:
        return tgt[_spread(len(tgt), budget)]
    return np.sort(np.concatenate([tgt, rest[_spread(len(rest), budget - len(tgt))]]))


def _spread(n: int, k: int) -> np.ndarray:
    """k distinct indices evenly over range(n), k <= n."""
    return (np.arange(k, dtype=np.int64) * n) // k


# --- argument checks ------------------------------------------------------------------------

def _real_array(name: str, value: Any) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype.kind not in "fiu":
        raise ValueError(f"{name}: expected a real number dtype, got {arr.dtype}")
    return arr


def _checked_scene(xyz_in: Any, rgb_in: Any, ids_in: Any,
                   ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Scene arrays checked against each other, non-finite points dropped."""
    xyz = _real_array("scene_xyz_m", xyz_in)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise ValueError(f"scene_xyz_m: expected shape [N, 3], got {list(xyz.shape)}")
    n = xyz.shape[0]
    rgb = ids = None
    if rgb_in is not None:
        rgb = np.asarray(rgb_in)
        if rgb.shape != (n, 3):
            raise ValueError(f"scene_rgb: expected shape [N, 3] with N={n}, got {list(rgb.shape)}")
        if rgb.dtype != np.uint8:
            raise ValueError(f"scene_rgb: expected dtype uint8, got {rgb.dtype}")
    if ids_in is not None:
        ids = np.asarray(ids_in)
        if ids.shape != (n,):
            raise ValueError(
                f"scene_instance_ids: expected shape [N] with N={n}, got {list(ids.shape)}")
        if ids.dtype.kind not in "iu":
            raise ValueError(f"scene_instance_ids: expected an integer dtype, got {ids.dtype}")
        ids = ids.astype(np.int64)
    xyz = xyz.astype(np.float32)
    finite = np.isfinite(xyz).all(axis=1)
    if not finite.all():
        xyz = xyz[finite]
        rgb = rgb[finite] if rgb is not None else None
        ids = ids[finite] if ids is not None else None
    return xyz, rgb, ids


def _checked_ids(target_ids: Sequence[int]) -> tuple[int, ...]:
    out = []
    for i, t in enumerate(target_ids):
        if isinstance(t, bool) or not isinstance(t, int | np.integer):
            raise ValueError(f"target_ids[{i}]: expected int, got {type(t).__name__}")
        out.append(int(t))
    return tuple(out)


def _vec3(name: str, value: Any) -> np.ndarray:
    v = _real_array(name, value).astype(np.float64)
    if v.shape != (3,):
        raise ValueError(f"{name}: expected shape [3], got {list(v.shape)}")
    if not np.isfinite(v).all():
        raise ValueError(f"{name}: expected finite values, got {v.tolist()}")
    return v


def _checked_grasp(g: Any, i: int) -> dict[str, Any]:
    """A grasp as plain data for the page; hand points that are not finite are dropped."""
    name = f"grasps[{i}]"
    if not isinstance(g, ViewerGrasp):
        raise ValueError(f"{name}: expected ViewerGrasp, got {type(g).__name__}")
    if isinstance(g.rank, bool) or not isinstance(g.rank, int | np.integer):
        raise ValueError(f"{name}.rank: expected int, got {type(g.rank).__name__}")
    if not isinstance(g.grasp_type, str):
        raise ValueError(f"{name}.grasp_type: expected str, got {type(g.grasp_type).__name__}")
    if isinstance(g.score, bool) or not isinstance(g.score, int | float | np.number):
        raise ValueError(f"{name}.score: expected float, got {type(g.score).__name__}")
    if not math.isfinite(float(g.score)):
        raise ValueError(f"{name}.score: expected a finite value, got {g.score}")
    if isinstance(g.contact_count, bool) or not isinstance(g.contact_count, int | np.integer):
        raise ValueError(
            f"{name}.contact_count: expected int, got {type(g.contact_count).__name__}")
    pts = _real_array(f"{name}.hand_points_m", g.hand_points_m)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"{name}.hand_points_m: expected shape [P, 3], got {list(pts.shape)}")
    pts = pts.astype(np.float32)
    pts = pts[np.isfinite(pts).all(axis=1)]
    T = _real_array(f"{name}.T_world_hand", g.T_world_hand).astype(np.float64)
    if T.shape != (4, 4):
        raise ValueError(f"{name}.T_world_hand: expected shape [4, 4], got {list(T.shape)}")
    if not np.isfinite(T).all():
        raise ValueError(f"{name}.T_world_hand: expected finite values")
    contact = _vec3(f"{name}.contact_point_m", g.contact_point_m)
    approach = _vec3(f"{name}.approach", g.approach)
    norm = float(np.linalg.norm(approach))
    # A grasp without a source (a replayed plan may lack one) has a zero approach: the page
    # then draws no arrow rather than refusing the whole plan.
    approach = approach / norm if norm > 1e-9 else np.zeros(3)
    return {"rank": int(g.rank), "type": g.grasp_type, "score": float(g.score),
            "contacts": int(g.contact_count), "points": pts,
            "T": [float(x) for x in T.reshape(-1)],
            "contact": [float(x) for x in contact], "approach": [float(x) for x in approach]}


def _checked_facts(facts: Mapping[str, str]) -> list[tuple[str, str]]:
    if not isinstance(facts, Mapping):
        raise ValueError(f"facts: expected a mapping, got {type(facts).__name__}")
    return [(str(k), str(v)) for k, v in facts.items()]


# --- data for the page ----------------------------------------------------------------------

def _b64(arr: np.ndarray, dtype: str) -> str:
    return base64.b64encode(np.ascontiguousarray(arr, dtype=dtype).tobytes()).decode("ascii")


# Kind of each scene point, one byte: what the page tints it as.
_KIND_BACKGROUND, _KIND_OTHER, _KIND_TARGET = 1, 2, 3


def _kinds(ids: np.ndarray, is_target: np.ndarray) -> np.ndarray:
    kind = np.where(ids == 0, _KIND_BACKGROUND, _KIND_OTHER).astype(np.uint8)
    kind[is_target] = _KIND_TARGET
    return kind


def _colour(position: int) -> tuple[int, int, int]:
    return _PALETTE[position % len(_PALETTE)]


def _initial_view(xyz: np.ndarray, is_target: np.ndarray,
                  grasps: list[dict[str, Any]]) -> dict[str, Any]:
    """Orbit centre (target centroid, else the scene's), a radius that frames the target and
    its grasps, and an elevated oblique direction."""
    focus = xyz[is_target] if is_target.any() else xyz
    contacts = np.array([g["contact"] for g in grasps], np.float64).reshape(-1, 3)
    if len(focus):
        centre = focus.astype(np.float64).mean(axis=0)
    elif len(contacts):
        centre = contacts.mean(axis=0)
    else:
        centre = np.zeros(3)
    framed = np.concatenate([focus.astype(np.float64), contacts,
                             *[g["points"].astype(np.float64) for g in grasps[:_DEFAULT_VISIBLE]]])
    if len(framed):
        # A high percentile, not the max: a few stray points must not shrink everything.
        radius = float(np.percentile(np.linalg.norm(framed - centre, axis=1), 98))
    else:
        radius = 0.3
    # Look from the side of the world origin (where the robot base usually is), turned 35
    # degrees so depth shows; a centre at the origin gets a fixed corner view.
    xy = centre[:2]
    base_az = math.atan2(-xy[1], -xy[0]) if np.hypot(*xy) > 0.05 else math.radians(-135)
    return {"center": [float(c) for c in centre], "radius": max(radius, _MIN_RADIUS_M),
            "az": base_az + math.radians(35), "el": math.radians(35)}


def _counts(scene_in: Any, xyz: np.ndarray, is_target: np.ndarray) -> str:
    given = int(np.asarray(scene_in).reshape(-1, 3).shape[0]) if np.size(scene_in) else 0
    text = f"{len(xyz):,} of {given:,} scene points drawn"
    if is_target.any():
        text += f", {int(is_target.sum()):,} on the target"
    return text


def _script_json(data: Any) -> str:
    """JSON that cannot close or comment its <script> block: every <, > and & is escaped
    (JSON.parse reads the \\u escapes back)."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


# --- the page -------------------------------------------------------------------------------

def _legend(grasps: list[dict[str, Any]], facts: list[tuple[str, str]]) -> str:
    if not grasps:
        reason = next((v for k, v in facts if k.strip().lower() in
                       {"empty_reason", "empty reason", "why no grasps"}), "")
        tail = f": {html.escape(reason)}" if reason else "."
        return f'<p class="empty">No grasps{tail}</p>'
    rows = []
    for i, g in enumerate(grasps):
        r, gr, b = _colour(i)
        checked = " checked" if i < _DEFAULT_VISIBLE else ""
        rows.append(
            f'<tr><td><input type="checkbox" data-grasp="{i}"{checked} '
            f'aria-label="show grasp {g["rank"]}"></td>'
            f'<td><span class="sw" style="background:rgb({r},{gr},{b})"></span>'
            f'{g["rank"]}</td><td>{html.escape(g["type"])}</td>'
            f'<td class="num">{g["score"]:.3f}</td><td class="num">{g["contacts"]}</td></tr>')
    buttons = ('<div class="btns"><button type="button" id="show-best">Best '
               f'{min(_DEFAULT_VISIBLE, len(grasps))}</button>'
               '<button type="button" id="show-all">All</button>'
               '<button type="button" id="show-none">None</button></div>')
    return (buttons + '<table class="legend"><thead><tr><th></th><th>rank</th><th>type</th>'
            '<th>score</th><th>contacts</th></tr></thead><tbody>' + "".join(rows)
            + "</tbody></table>")


def _facts_table(facts: list[tuple[str, str]]) -> str:
    if not facts:
        return ""
    rows = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>"
                   for k, v in facts)
    return f'<h2>Facts</h2><table class="facts">{rows}</table>'


def _page(title: str, data: dict[str, Any], grasps: list[dict[str, Any]],
          facts: list[tuple[str, str]], counts: str) -> str:
    t = html.escape(title)
    return "".join([
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n',
        # No fetch of any kind is allowed: the page carries everything it draws.
        '<meta http-equiv="Content-Security-Policy" content="default-src \'none\'; '
        "script-src 'unsafe-inline'; style-src 'unsafe-inline'; img-src data:\">\n",
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n',
        f"<title>{t}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n",
        f'<aside id="panel">\n<h1>{t}</h1>\n<h2>Grasps</h2>\n{_legend(grasps, facts)}\n',
        '<h2>View</h2>\n<div class="btns"><button type="button" id="reset-view">Reset view'
        '</button></div>\n<label><input type="checkbox" id="show-scene" checked> scene</label>'
        '\n<label><input type="checkbox" id="highlight" checked> highlight target</label>\n',
        f'<p class="hint">{html.escape(counts)}.<br>Drag: orbit. Shift-drag or right-drag: pan. '
        "Wheel: zoom. R: reset.</p>\n",
        f"{_facts_table(facts)}\n</aside>\n",
        '<main id="stage"><canvas id="view"></canvas></main>\n',
        f'<script type="application/json" id="viewer-data">{_script_json(data)}</script>\n',
        f"<script>{_JS}</script>\n</body>\n</html>\n",
    ])


_CSS = """
html,body{margin:0;height:100%;overflow:hidden;background:#15171c;color:#dde1e7;
  font:13px/1.4 system-ui,-apple-system,"Segoe UI",sans-serif}
body{display:flex}
#panel{width:360px;flex:none;overflow-y:auto;padding:10px 14px;box-sizing:border-box;
  background:#1d2027;border-right:1px solid #2c313a}
#panel h1{font-size:15px;margin:2px 0 10px;word-break:break-word}
#panel h2{font-size:12px;text-transform:uppercase;letter-spacing:.06em;color:#8d96a5;
  margin:14px 0 6px}
#stage{flex:1;position:relative;min-width:0}
#view{position:absolute;inset:0;width:100%;height:100%;display:block;cursor:grab;
  touch-action:none}
#view.dragging{cursor:grabbing}
table{border-collapse:collapse;width:100%}
td,th{padding:2px 4px;text-align:left;vertical-align:top}
.legend td.num{text-align:right;font-variant-numeric:tabular-nums}
.legend th{color:#8d96a5;font-weight:normal}
.facts th{color:#8d96a5;font-weight:normal;white-space:pre;width:38%}
.facts td{word-break:break-word}
.sw{display:inline-block;width:10px;height:10px;border-radius:2px;margin-right:5px}
.btns{display:flex;gap:6px;margin:4px 0 6px}
button{background:#2b303a;color:#dde1e7;border:1px solid #3a404c;border-radius:4px;
  padding:3px 10px;font:inherit;cursor:pointer}
button:hover{background:#353b47}
label{display:block;margin:2px 0}
.hint{color:#8d96a5;font-size:12px}
.empty{color:#f0b060}
"""

# Constant: nothing the caller passes is interpolated into the code, only into the JSON.
_JS = r"""
(function () {
  'use strict';
  var D = JSON.parse(document.getElementById('viewer-data').textContent);

  function bytes(s) {
    var bin = atob(s || ''), out = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out;
  }
  function floats(s) {
    // DataView reads little-endian whatever the machine's byte order.
    var b = bytes(s), dv = new DataView(b.buffer), n = b.length >> 2;
    var out = new Float32Array(n);
    for (var i = 0; i < n; i++) out[i] = dv.getFloat32(4 * i, true);
    return out;
  }

  // ---- every point in one buffer (scene, then each hand) so one sort orders a frame ----
  var sceneXYZ = floats(D.scene.xyz), nScene = sceneXYZ.length / 3;
  var sceneRGB = D.scene.rgb === null ? null : bytes(D.scene.rgb);
  var sceneKind = D.scene.kind === null ? null : bytes(D.scene.kind);
  var grasps = D.grasps.map(function (g) { g.xyz = floats(g.pts); return g; });
  var nTotal = nScene;
  grasps.forEach(function (g) { nTotal += g.xyz.length / 3; });

  var X = new Float32Array(nTotal * 3);
  var owner = new Int32Array(nTotal);      // -1 = scene, else the grasp's index
  var colPlain = new Uint8Array(nTotal * 3);
  var colHi = new Uint8Array(nTotal * 3);  // scene colours with the target highlighted
  var normal = new Float32Array(nTotal * 3);  // hand points: rough outward direction
  X.set(sceneXYZ, 0);
  for (var i = 0; i < nScene; i++) {
    owner[i] = -1;
    var kind = sceneKind ? sceneKind[i] : 0;
    var r, g, b;
    if (sceneRGB) { r = sceneRGB[3 * i]; g = sceneRGB[3 * i + 1]; b = sceneRGB[3 * i + 2]; }
    else if (kind === 1) { r = 95; g = 97; b = 104; }
    else { r = 160; g = 163; b = 172; }
    colPlain[3 * i] = r; colPlain[3 * i + 1] = g; colPlain[3 * i + 2] = b;
    if (kind === 3) {
      // Target: brighter and pulled toward a warm orange.
      if (sceneRGB) {
        r = Math.min(255, 0.65 * r + 0.35 * 255 + 20);
        g = Math.min(255, 0.65 * g + 0.35 * 170 + 20);
        b = Math.min(255, 0.65 * b + 0.35 * 60 + 10);
      } else { r = 255; g = 175; b = 70; }
    } else if (kind !== 0) {
      // Everything else: desaturated and dimmed so the target stands out.
      var grey = 0.3 * r + 0.59 * g + 0.11 * b, dim = kind === 1 ? 0.75 : 0.85;
      r = dim * (0.45 * r + 0.55 * grey); g = dim * (0.45 * g + 0.55 * grey);
      b = dim * (0.45 * b + 0.55 * grey);
    }
    colHi[3 * i] = r; colHi[3 * i + 1] = g; colHi[3 * i + 2] = b;
  }
  var at = nScene;
  grasps.forEach(function (gr, k) {
    var p = gr.xyz, n = p.length / 3, cx = 0, cy = 0, cz = 0, j;
    for (j = 0; j < n; j++) { cx += p[3 * j]; cy += p[3 * j + 1]; cz += p[3 * j + 2]; }
    if (n) { cx /= n; cy /= n; cz /= n; }
    X.set(p, 3 * at);
    for (j = 0; j < n; j++, at++) {
      owner[at] = k;
      for (var c = 0; c < 3; c++) colPlain[3 * at + c] = colHi[3 * at + c] = gr.color[c];
      // Away from the hand's centroid: no normals are sent, and this gives shape enough.
      var nx = p[3 * j] - cx, ny = p[3 * j + 1] - cy, nz = p[3 * j + 2] - cz;
      var len = Math.sqrt(nx * nx + ny * ny + nz * nz) || 1;
      normal[3 * at] = nx / len; normal[3 * at + 1] = ny / len; normal[3 * at + 2] = nz / len;
    }
  });

  // ---- state ----
  var visible = grasps.map(function (g, k) { return k < D.visible; });
  var showScene = true, highlight = true;
  var V = D.view, FOV = 45 * Math.PI / 180;
  var cam = { target: V.center.slice(), az: V.az, el: V.el, dist: 1 };
  var fitDist = 1;

  var canvas = document.getElementById('view');
  var ctx = canvas.getContext('2d');
  var W = 1, H = 1, dpr = 1, img = null, buf32 = null;
  var littleEndian = new Uint8Array(new Uint32Array([1]).buffer)[0] === 1;
  function pack(r, g, b) {
    return littleEndian ? ((255 << 24) | (b << 16) | (g << 8) | r) >>> 0
                        : ((r << 24) | (g << 16) | (b << 8) | 255) >>> 0;
  }
  var BG = pack(21, 23, 28);

  var pending = false;
  function requestDraw() {
    if (!pending) { pending = true; window.requestAnimationFrame(draw); }
  }

  function fit() {
    // Distance at which the view sphere fills the narrower field of view.
    var half = Math.min(FOV / 2, Math.atan(Math.tan(FOV / 2) * W / H));
    return 1.3 * V.radius / Math.sin(half);
  }
  function resetView() {
    cam.target = V.center.slice(); cam.az = V.az; cam.el = V.el;
    cam.dist = fitDist = fit();
    requestDraw();
  }
  function resize() {
    var rect = canvas.getBoundingClientRect();
    dpr = window.devicePixelRatio || 1;
    var w = Math.max(1, Math.round(rect.width * dpr));
    var h = Math.max(1, Math.round(rect.height * dpr));
    if (w === W && h === H && img) return;
    W = w; H = h; canvas.width = W; canvas.height = H;
    img = ctx.createImageData(W, H);
    buf32 = new Uint32Array(img.data.buffer);
    requestDraw();
  }

  function basis() {
    var ce = Math.cos(cam.el), se = Math.sin(cam.el), ca = Math.cos(cam.az), sa = Math.sin(cam.az);
    var back = [ce * ca, ce * sa, se];  // target -> eye
    var eye = [cam.target[0] + cam.dist * back[0], cam.target[1] + cam.dist * back[1],
               cam.target[2] + cam.dist * back[2]];
    var f = [-back[0], -back[1], -back[2]];
    // right = f x z_up, up = right x f: z stays up on screen (|el| < 90 degrees).
    var rl = Math.hypot(f[1], f[0]) || 1;
    var rt = [f[1] / rl, -f[0] / rl, 0];
    var up = [rt[1] * f[2] - rt[2] * f[1], rt[2] * f[0] - rt[0] * f[2],
              rt[0] * f[1] - rt[1] * f[0]];
    var focal = (H / 2) / Math.tan(FOV / 2);
    return { eye: eye, f: f, r: rt, u: up, focal: focal, near: Math.max(1e-4, cam.dist * 1e-3) };
  }
  function toCam(B, p) {
    var dx = p[0] - B.eye[0], dy = p[1] - B.eye[1], dz = p[2] - B.eye[2];
    return [dx * B.r[0] + dy * B.r[1] + dz * B.r[2], dx * B.u[0] + dy * B.u[1] + dz * B.u[2],
            dx * B.f[0] + dy * B.f[1] + dz * B.f[2]];
  }
  function toScreen(B, c) {
    return [W / 2 + B.focal * c[0] / c[2], H / 2 - B.focal * c[1] / c[2]];
  }

  var PX = new Float32Array(nTotal), PY = new Float32Array(nTotal), PZ = new Float32Array(nTotal);
  var IDX = new Int32Array(nTotal), ORDER = new Int32Array(nTotal), BIN = new Uint16Array(nTotal);
  var NBINS = 4096, BINS = new Uint32Array(NBINS + 1);

  function draw() {
    pending = false;
    if (!img) return;
    var B = basis();
    buf32.fill(BG);
    var ex = B.eye[0], ey = B.eye[1], ez = B.eye[2];
    var r0 = B.r[0], r1 = B.r[1], r2 = B.r[2], u0 = B.u[0], u1 = B.u[1], u2 = B.u[2];
    var f0 = B.f[0], f1 = B.f[1], f2 = B.f[2], focal = B.focal, near = B.near;
    var hw = W / 2, hh = H / 2, m = 0, zmin = Infinity, zmax = -Infinity, i;
    for (i = 0; i < nTotal; i++) {
      var o = owner[i];
      if (o < 0 ? !showScene : !visible[o]) continue;
      var dx = X[3 * i] - ex, dy = X[3 * i + 1] - ey, dz = X[3 * i + 2] - ez;
      var zc = dx * f0 + dy * f1 + dz * f2;
      if (zc <= near) continue;
      var sx = hw + focal * (dx * r0 + dy * r1 + dz * r2) / zc;
      var sy = hh - focal * (dx * u0 + dy * u1 + dz * u2) / zc;
      if (sx < -8 || sy < -8 || sx > W + 8 || sy > H + 8) continue;
      IDX[m] = i; PX[m] = sx; PY[m] = sy; PZ[m] = zc; m++;
      if (zc < zmin) zmin = zc;
      if (zc > zmax) zmax = zc;
    }
    // Painter's order, far to near, by a counting sort on depth: linear in the points.
    var span = zmax - zmin || 1, k;
    BINS.fill(0);
    for (k = 0; k < m; k++) {
      BIN[k] = Math.min(NBINS - 1, ((zmax - PZ[k]) / span * NBINS) | 0);
      BINS[1 + BIN[k]]++;
    }
    for (k = 1; k <= NBINS; k++) BINS[k] += BINS[k - 1];
    for (k = 0; k < m; k++) ORDER[BINS[BIN[k]]++] = k;

    // Slightly bigger points when zoomed in, never huge.
    var size = Math.max(1, Math.min(8, Math.round(dpr * 2 * Math.pow(fitDist / cam.dist, 0.3))));
    var half = size >> 1;
    var col = highlight ? colHi : colPlain;
    for (var q = 0; q < m; q++) {
      k = ORDER[q]; i = IDX[k];
      // Depth cue: farther points darker, so the cloud reads as 3-D without normals.
      var s = 1 - 0.35 * (PZ[k] - zmin) / span;
      if (owner[i] >= 0) {
        var lam = -(normal[3 * i] * f0 + normal[3 * i + 1] * f1 + normal[3 * i + 2] * f2);
        s *= 0.55 + 0.45 * Math.max(0, lam);
      }
      var px = pack((col[3 * i] * s) | 0, (col[3 * i + 1] * s) | 0, (col[3 * i + 2] * s) | 0);
      var x0 = Math.max(0, Math.round(PX[k]) - half), y0 = Math.max(0, Math.round(PY[k]) - half);
      var x1 = Math.min(W, x0 + size), y1 = Math.min(H, y0 + size);
      for (var y = y0; y < y1; y++) {
        var row = y * W;
        for (var x = x0; x < x1; x++) buf32[row + x] = px;
      }
    }
    ctx.putImageData(img, 0, 0);
    if (m === 0 && nTotal === 0) {
      ctx.fillStyle = '#8d96a5';
      ctx.font = (14 * dpr) + 'px system-ui, sans-serif';
      ctx.textAlign = 'center';
      ctx.fillText('no points to draw', W / 2, H / 2);
      ctx.textAlign = 'start';
    }
    overlays(B);
    gizmo(B);
  }

  // A world segment, clipped at the near plane; false when wholly behind the camera.
  function segment(B, a, b) {
    var ca = toCam(B, a), cb = toCam(B, b);
    if (ca[2] <= B.near && cb[2] <= B.near) return false;
    if (ca[2] <= B.near || cb[2] <= B.near) {
      var t = (B.near - ca[2]) / (cb[2] - ca[2]);
      var cut = [ca[0] + t * (cb[0] - ca[0]), ca[1] + t * (cb[1] - ca[1]), B.near];
      if (ca[2] <= B.near) ca = cut; else cb = cut;
    }
    return [toScreen(B, ca), toScreen(B, cb)];
  }
  function line(B, a, b, style, width) {
    var s = segment(B, a, b);
    if (!s) return null;
    ctx.strokeStyle = style; ctx.lineWidth = width * dpr;
    ctx.beginPath(); ctx.moveTo(s[0][0], s[0][1]); ctx.lineTo(s[1][0], s[1][1]); ctx.stroke();
    return s;
  }
  function rgb(c) { return 'rgb(' + c[0] + ',' + c[1] + ',' + c[2] + ')'; }

  var AXES = [['#ff3b30', 0], ['#34c759', 1], ['#3a7bff', 2]];
  function overlays(B) {
    ctx.lineCap = 'round';
    // Worst first, so the best grasp's marks end up on top.
    for (var k = grasps.length - 1; k >= 0; k--) {
      if (!visible[k]) continue;
      var g = grasps[k], T = g.T, c = g.contact, a = g.approach;
      var o = [T[3], T[7], T[11]];
      AXES.forEach(function (ax) {
        var j = ax[1], vx = T[j], vy = T[4 + j], vz = T[8 + j];
        var len = Math.sqrt(vx * vx + vy * vy + vz * vz) || 1, s = 0.03 / len;
        line(B, o, [o[0] + vx * s, o[1] + vy * s, o[2] + vz * s], ax[0], 2);
      });
      if (a[0] || a[1] || a[2]) {
        var start = [c[0] - 0.06 * a[0], c[1] - 0.06 * a[1], c[2] - 0.06 * a[2]];
        line(B, start, c, 'rgba(0,0,0,0.6)', 4.5);
        var s = line(B, start, c, rgb(g.color), 2.5);
        if (s) {
          var dx = s[1][0] - s[0][0], dy = s[1][1] - s[0][1], l = Math.hypot(dx, dy);
          if (l > 4 * dpr) {
            var ux = dx / l, uy = dy / l, h = Math.min(10 * dpr, l * 0.5);
            ctx.beginPath();
            ctx.moveTo(s[1][0], s[1][1]);
            ctx.lineTo(s[1][0] - h * ux + 0.5 * h * uy, s[1][1] - h * uy - 0.5 * h * ux);
            ctx.lineTo(s[1][0] - h * ux - 0.5 * h * uy, s[1][1] - h * uy + 0.5 * h * ux);
            ctx.closePath(); ctx.fillStyle = rgb(g.color); ctx.fill();
          }
        }
      }
      var cc = toCam(B, c);
      if (cc[2] > B.near) {
        var p = toScreen(B, cc);
        ctx.beginPath(); ctx.arc(p[0], p[1], 3.5 * dpr, 0, 2 * Math.PI);
        ctx.fillStyle = '#ffffff'; ctx.fill();
        ctx.lineWidth = 1.5 * dpr; ctx.strokeStyle = rgb(g.color); ctx.stroke();
        ctx.font = (11 * dpr) + 'px system-ui, sans-serif';
        ctx.fillStyle = rgb(g.color);
        ctx.fillText('#' + g.rank, p[0] + 6 * dpr, p[1] - 6 * dpr);
      }
    }
  }
  // World axes in the bottom-left corner: which way x, y and z point from here.
  function gizmo(B) {
    var cx = 36 * dpr, cy = H - 36 * dpr, L = 24 * dpr;
    var ends = [0, 1, 2].map(function (j) {
      var e = [0, 0, 0]; e[j] = 1;
      return { j: j, x: cx + L * (e[0] * B.r[0] + e[1] * B.r[1] + e[2] * B.r[2]),
               y: cy - L * (e[0] * B.u[0] + e[1] * B.u[1] + e[2] * B.u[2]),
               z: e[0] * B.f[0] + e[1] * B.f[1] + e[2] * B.f[2] };
    }).sort(function (p, q) { return q.z - p.z; });
    ctx.font = (11 * dpr) + 'px system-ui, sans-serif';
    ends.forEach(function (e) {
      ctx.strokeStyle = ctx.fillStyle = AXES[e.j][0]; ctx.lineWidth = 2 * dpr;
      ctx.beginPath(); ctx.moveTo(cx, cy); ctx.lineTo(e.x, e.y); ctx.stroke();
      ctx.fillText('xyz'[e.j], e.x + 2 * dpr, e.y - 2 * dpr);
    });
  }

  // ---- interaction ----
  var drag = null;
  canvas.addEventListener('contextmenu', function (ev) { ev.preventDefault(); });
  canvas.addEventListener('pointerdown', function (ev) {
    var pan = ev.button === 2 || ev.button === 1 || (ev.button === 0 && ev.shiftKey);
    if (ev.button !== 0 && !pan) return;
    drag = { pan: pan, x: ev.clientX, y: ev.clientY, id: ev.pointerId };
    if (canvas.setPointerCapture) canvas.setPointerCapture(ev.pointerId);
    canvas.classList.add('dragging');
    ev.preventDefault();
  });
  canvas.addEventListener('pointermove', function (ev) {
    if (!drag || ev.pointerId !== drag.id) return;
    var dx = ev.clientX - drag.x, dy = ev.clientY - drag.y;
    drag.x = ev.clientX; drag.y = ev.clientY;
    if (!dx && !dy) return;
    if (drag.pan) {
      var B = basis(), per = 2 * cam.dist * Math.tan(FOV / 2) / H * dpr;
      for (var c = 0; c < 3; c++) cam.target[c] += (-dx * B.r[c] + dy * B.u[c]) * per;
    } else {
      cam.az -= dx * 0.008;
      cam.el = Math.max(-1.55, Math.min(1.55, cam.el + dy * 0.008));
    }
    requestDraw();
  });
  function endDrag(ev) {
    if (!drag || ev.pointerId !== drag.id) return;
    drag = null; canvas.classList.remove('dragging');
  }
  canvas.addEventListener('pointerup', endDrag);
  canvas.addEventListener('pointercancel', endDrag);
  canvas.addEventListener('wheel', function (ev) {
    ev.preventDefault();
    var d = ev.deltaY * (ev.deltaMode === 1 ? 16 : ev.deltaMode === 2 ? 400 : 1);
    cam.dist = Math.max(V.radius * 0.02, Math.min(V.radius * 200, cam.dist * Math.exp(d * 0.0015)));
    requestDraw();
  }, { passive: false });

  function byId(id) { return document.getElementById(id); }
  var boxes = Array.prototype.slice.call(document.querySelectorAll('input[data-grasp]'));
  boxes.forEach(function (box) {
    box.addEventListener('change', function () {
      visible[+box.getAttribute('data-grasp')] = box.checked; requestDraw();
    });
  });
  function showFirst(n) {
    boxes.forEach(function (box) {
      var k = +box.getAttribute('data-grasp');
      box.checked = visible[k] = k < n;
    });
    requestDraw();
  }
  [['show-best', D.visible], ['show-all', grasps.length], ['show-none', 0]].forEach(function (b) {
    var el = byId(b[0]);
    if (el) el.addEventListener('click', function () { showFirst(b[1]); });
  });
  byId('reset-view').addEventListener('click', resetView);
  byId('show-scene').addEventListener('change', function (ev) {
    showScene = ev.target.checked; requestDraw();
  });
  byId('highlight').addEventListener('change', function (ev) {
    highlight = ev.target.checked; requestDraw();
  });
  window.addEventListener('keydown', function (ev) {
    if ((ev.key === 'r' || ev.key === 'R') && !ev.ctrlKey && !ev.metaKey && !ev.altKey) resetView();
  });
  window.addEventListener('resize', resize);

  resize();
  resetView();
})();
"""
