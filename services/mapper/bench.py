"""Mapper benchmark: latency and throughput of ``map_grasps`` on synthetic CGRs.

The scene is 20,000 points sampled on the surfaces of random boxes and cylinders standing on
a table (z = 0), plus table points around them; CGRs are antipodal pairs on those primitives
with approaches sampled perpendicular to the baseline from the upper hemisphere. Collision
filtering (scene cloud + table plane) is on. Deterministic (seeded).
"""

from __future__ import annotations

import time

import numpy as np

from services.hands.registry import load_hand
from services.mapper.core import CGRs, MapperOptions, map_grasps

SCENE_POINTS = 20_000


def synthetic_scene(
    rng: np.random.Generator, n_objects: int = 8
) -> tuple[np.ndarray, list[dict[str, np.ndarray | float | str]]]:
    """Points [20000, 3] on objects + table, and the object descriptions."""
    objects: list[dict[str, np.ndarray | float | str]] = []
    grid = np.stack(np.meshgrid([-0.2, 0.0, 0.2], [-0.15, 0.15], indexing="ij"), -1).reshape(-1, 2)
    for k in range(n_objects):
        centre = grid[k % len(grid)] + rng.uniform(-0.03, 0.03, 2) + (k // len(grid)) * 0.1
        if k % 2 == 0:
            size = rng.uniform([0.03, 0.03, 0.05], [0.09, 0.09, 0.2])
            objects.append(
                {"kind": "box", "centre": centre, "size": size, "yaw": float(rng.uniform(0, np.pi))}
            )
        else:
            objects.append(
                {
                    "kind": "cylinder",
                    "centre": centre,
                    "radius": float(rng.uniform(0.015, 0.045)),
                    "height": float(rng.uniform(0.06, 0.2)),
                }
            )
    n_table = SCENE_POINTS // 5
    n_obj = (SCENE_POINTS - n_table) // n_objects
    pts = [
        np.column_stack(
            [rng.uniform(-0.4, 0.4, n_table), rng.uniform(-0.3, 0.3, n_table), np.zeros(n_table)]
        )
    ]
    for ob in objects:
        pts.append(_sample_object(rng, ob, n_obj))
    cloud = np.concatenate(pts)
    return cloud[:SCENE_POINTS], objects


def _yaw(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _sample_object(rng: np.random.Generator, ob: dict, n: int) -> np.ndarray:
    if ob["kind"] == "box":
        size = np.asarray(ob["size"])
        p = rng.uniform(-0.5, 0.5, (n, 3)) * size
        face = rng.integers(0, 3, n)
        p[np.arange(n), face] = np.sign(rng.uniform(-1, 1, n)) * size[face] / 2
        p = p @ _yaw(ob["yaw"]).T
        p[:, 2] += size[2] / 2
    else:
        ang = rng.uniform(0, 2 * np.pi, n)
        p = np.column_stack(
            [
                ob["radius"] * np.cos(ang),
                ob["radius"] * np.sin(ang),
                rng.uniform(0, ob["height"], n),
            ]
        )
    p[:, :2] += ob["centre"]
    return p


def synthetic_cgrs(rng: np.random.Generator, objects: list[dict], n: int) -> CGRs:
    """Antipodal CGRs on the objects: p_c on a side face, baseline through the object."""
    k = rng.integers(0, len(objects), n)
    p = np.zeros((n, 3))
    vb = np.zeros((n, 3))
    w = np.zeros(n)
    for i, ob in enumerate(objects):  # loop over objects (a handful), vectorised inside
        sel = np.flatnonzero(k == i)
        m = sel.size
        if ob["kind"] == "box":
            size = np.asarray(ob["size"])
            axis = rng.integers(0, 2, m)
            d = np.zeros((m, 3))
            d[np.arange(m), axis] = 1.0
            local = rng.uniform(-0.4, 0.4, (m, 3)) * size
            local[np.arange(m), axis] = -size[axis] / 2
            R = _yaw(ob["yaw"])
            p[sel] = local @ R.T + np.array([*ob["centre"], size[2] / 2])
            vb[sel] = d @ R.T
            w[sel] = size[axis]
        else:
            ang = rng.uniform(0, 2 * np.pi, m)
            radial = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(m)])
            p[sel] = np.column_stack(
                [
                    ob["centre"][0] + ob["radius"] * radial[:, 0],
                    ob["centre"][1] + ob["radius"] * radial[:, 1],
                    rng.uniform(0.2, 0.8, m) * ob["height"],
                ]
            )
            vb[sel] = -radial
            w[sel] = 2 * ob["radius"]
    # Approach perpendicular to the baseline, from above the horizon.
    helper = np.where(np.abs(vb[:, 2:3]) < 0.9, np.array([0.0, 0.0, 1.0]), np.array([1.0, 0, 0]))
    e1 = np.cross(vb, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(vb, e1)
    ang = rng.uniform(0, 2 * np.pi, n)
    va = np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2
    va = np.where(va[:, 2:3] > 0, -va, va)  # move downward or sideways, never up
    return CGRs(p, va, vb, w, rng.uniform(0.1, 1.0, n))


# The paper's setting: five depths over 0..0.05 m.
PAPER = MapperOptions(depths_m=np.linspace(0.0, 0.05, 5))


def run_mapper_bench(
    hands: list[str], sizes: tuple[int, ...] = (100, 1000, 5000), repeats: int = 7, seed: int = 0
) -> list[dict]:
    """Rows {hand, cgrs, candidates, p50_ms, p95_ms, candidates_per_s}; candidates = CGR x
    type x depth combinations the mapper evaluated (width inside the type's range)."""
    rng = np.random.default_rng(seed)
    cloud, objects = synthetic_scene(rng)
    rows = []
    for name in hands:
        hand = load_hand(name)
        hand.lookup_spheres(np.zeros(1, dtype=np.int64), np.zeros(1))  # build sphere table
        for n in sizes:
            cgrs = synthetic_cgrs(rng, objects, n)
            map_grasps(cgrs, hand, scene_cloud_m=cloud, table=0.0, options=PAPER)  # warm-up
            times = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                res = map_grasps(cgrs, hand, scene_cloud_m=cloud, table=0.0, options=PAPER)
                times.append(time.perf_counter() - t0)
            ms = np.array(times) * 1e3
            rows.append(
                {
                    "hand": name,
                    "cgrs": n,
                    "candidates": res.generated,
                    "valid": len(res),
                    "p50_ms": float(np.percentile(ms, 50)),
                    "p95_ms": float(np.percentile(ms, 95)),
                    "candidates_per_s": float(res.generated / np.median(times)),
                }
            )
    return rows


def write_markdown(result: dict) -> str:
    lines = ["### Mapper: CGRs x all types x 5 depths, collision filter on a 20k-point scene",
             "", f"commit `{result['commit']}`, {result['cpus']} CPUs, `{result['command']}`",
             "", "| hand | CGRs | candidates | p50 ms | p95 ms | candidates/s |",
             "|---|---|---|---|---|---|"]
    for r in result["rows"]:
        lines.append(f"| {r['hand']} | {r['cgrs']} | {r['candidates']} | {r['p50_ms']:.1f} | "
                     f"{r['p95_ms']:.1f} | {r['candidates_per_s']:,.0f} |")
    return "\n".join(lines) + "\n"
