"""`adavlg bench e2e`: POST /v1/grasps latency per mode through the public SDK (gRPC twin).

Rows ``{"mode", "views", "hand", "p50_ms", "p95_ms", "stage_ms"}`` (stage_ms are medians).
Scenes come from the validation split (no held-out data is needed for latency).
"""

from __future__ import annotations

import json
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from adavlg.client import cgr_array
from services.commands import run_provenance
from services.stack import stack_client
from sim_harness.cameras import render
from sim_harness.loop import views_from_frames
from sim_harness.scenes import generate_scene, load_scene_world


def _row(mode: str, views: int, hand: str, results: list[Any], wall_ms: list[float],
         ) -> dict[str, Any]:
    stages = sorted({k for r in results for k in r.stage_ms})
    return {"mode": mode, "views": views, "hand": hand,
            "p50_ms": float(np.percentile(wall_ms, 50)),
            "p95_ms": float(np.percentile(wall_ms, 95)), "requests": len(wall_ms),
            "stage_ms": {k: float(np.median([r.stage_ms.get(k, 0.0) for r in results]))
                         for k in stages}}


def run_e2e_bench(out: Path, repeats: int = 20, hand: str = "allegro") -> int:
    scene = generate_scene("validation", "dense", 10_500)
    world = load_scene_world(scene)
    try:
        frames = [render(world.client_id, c) for c in scene.cameras]
    finally:
        world.close()
    views = views_from_frames(frames)
    rows = []
    with stack_client() as client:
        for n_views in (1, 5):
            subset = views[-1:] if n_views == 1 else views  # the top-down view alone
            client.plan(subset, hand, max_candidates=64)  # warm-up
            results, wall = [], []
            for _ in range(repeats):
                t0 = time.perf_counter()
                results.append(client.plan(subset, hand, max_candidates=64))
                wall.append((time.perf_counter() - t0) * 1000)
            rows.append(_row("cluttered", n_views, hand, results, wall))
            print(f"  cluttered {n_views} view(s): p50 {rows[-1]['p50_ms']:.0f} ms, "
                  f"p95 {rows[-1]['p95_ms']:.0f} ms, perception "
                  f"{rows[-1]['stage_ms'].get('perception', 0):.0f} ms")
        # Interface mode: 500 CGRs on a 2,000-point object.
        pts = np.random.default_rng(0).uniform(-0.05, 0.05, (2000, 3)).astype(np.float32)
        n = 500
        rng = np.random.default_rng(1)
        cg = cgr_array(pts[:n], np.tile([0, 0, -1.0], (n, 1)), np.tile([1.0, 0, 0], (n, 1)),
                       rng.uniform(0.03, 0.08, n), rng.uniform(0.2, 1, n))
        results, wall = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            results.append(client.plan_interface(hand, pts, cg, table_z_m=-0.06,
                                                 max_candidates=64))
            wall.append((time.perf_counter() - t0) * 1000)
        rows.append(_row("interface", 0, hand, results, wall))
        print(f"  interface 500 CGRs: p50 {rows[-1]['p50_ms']:.0f} ms")
        # Throughput with 4 concurrent clients in cluttered mode, 5 views.
        t0 = time.perf_counter()
        with ThreadPoolExecutor(4) as pool:
            list(pool.map(lambda _: client.plan(views, hand, max_candidates=64), range(16)))
        throughput = 16 / (time.perf_counter() - t0)
    result = {"bench": "e2e", **run_provenance(), "command": f"adavlg bench e2e --out {out}",
              "resolution": [frames[0].camera.intrinsics.width,
                             frames[0].camera.intrinsics.height],
              "rows": rows, "cluttered_5_views_throughput_rps_4_clients": throughput}
    out.write_text(json.dumps(result, indent=2) + "\n")
    lines = ["| mode | views | p50 ms | p95 ms | perception ms | mapper ms | scorer ms |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['mode']} | {r['views']} | {r['p50_ms']:.0f} | {r['p95_ms']:.0f} | "
                     f"{r['stage_ms'].get('perception', 0):.0f} | "
                     f"{r['stage_ms'].get('mapper', 0):.0f} | "
                     f"{r['stage_ms'].get('scorer', 0):.0f} |")
    lines.append(f"\nThroughput, cluttered 5 views, 4 concurrent clients: {throughput:.2f} req/s")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0
