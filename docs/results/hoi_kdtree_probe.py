"""HOI + model throughput with the HOI's nearest-neighbour queries on scipy's cKDTree (the
tree before 2026-12-18) and on pykdtree (served since), interleaved pass by pass in one
process so that the machine's drift hits both alike; first checks that both give the same
contacts bit for bit.

    python docs/results/hoi_kdtree_probe.py [rounds]   (default 5; writes hoi_kdtree.json)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

import services.scorer.hoi as hoi
from services.scorer.bench import service_requests, throughput
from services.scorer.model import SERVED_WEIGHTS, load_model

PYKDTREE = (hoi.KDTree, hoi._query)


class _Scipy:
    """The previous tree: cKDTree, leaves of 64, unbalanced, `workers` threads."""

    def __init__(self, points: np.ndarray, leafsize: int = 16) -> None:
        self.tree = cKDTree(points, leafsize=64, balanced_tree=False)


def _scipy_query(tree: _Scipy, points: np.ndarray, bound_m: float, workers: int):
    return tree.tree.query(points, k=1, distance_upper_bound=bound_m, workers=workers)


def use(kind: str) -> None:
    hoi.KDTree, hoi._query = (_Scipy, _scipy_query) if kind == "scipy" else PYKDTREE


def main(rounds: int) -> dict:
    jobs = service_requests(Path("data/scorer/v2/heldout"))
    for hand, T, q, types, width_m, pts, nrm, q_pre in jobs:
        frames = hoi.grasp_frames(hand, types, width_m)
        out = {}
        for kind in ("scipy", "pykdtree"):
            use(kind)
            out[kind] = hoi.extract_hoi(hand, T, q, frames, pts, nrm,
                                        q_closing=hoi.squeeze_target(q, q_pre))
        for field in ("features", "mask", "counts", "closing"):
            assert np.array_equal(getattr(out["scipy"], field), getattr(out["pykdtree"], field))
    model = load_model(SERVED_WEIGHTS)
    runs: dict[str, list[float]] = {}
    for r in range(rounds):
        for kind in ("scipy", "pykdtree"):
            use(kind)
            for threads, concurrency in ((1, 1), (1, 2)):
                rate = throughput(model, jobs, threads=threads,
                                  concurrency=concurrency)["candidates_per_s"]
                runs.setdefault(f"{kind} {threads}x{concurrency}", []).append(rate)
        print(f"round {r + 1}/{rounds}: " + ", ".join(f"{k} {v[-1]:,.0f}/s"
                                                    for k, v in runs.items()), flush=True)
    use("pykdtree")
    return {"requests": len(jobs), "candidates": int(sum(len(j[1]) for j in jobs)),
            "identical_contacts": True, "rounds": rounds,
            "median_candidates_per_s": {k: float(np.median(v)) for k, v in runs.items()},
            "candidates_per_s_runs": runs}


if __name__ == "__main__":
    result = main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
    Path(__file__).with_name("hoi_kdtree.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result["median_candidates_per_s"], indent=2))
