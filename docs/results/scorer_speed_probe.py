"""HOI + model throughput before and after the 2026-12-18 speed changes, taking turns pass by
pass in one process so that the machine's drift hits both alike.

*before*: the HOI's nearest-neighbour queries on scipy's cKDTree and the attention mask from
argpartition + scatter (as served until 2026-12-18 07:00Z); *after*: pykdtree and the k-th
smallest distance (as served since). Checks first that both give the same contacts bit for
bit and the same beta to float rounding.

    python docs/results/scorer_speed_probe.py [rounds]   (default 5; writes scorer_speed.json)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import torch
from scipy.spatial import cKDTree

import services.scorer.hoi as hoi
import services.scorer.model as model_module
from services.scorer.bench import service_requests, throughput
from services.scorer.train import predict

AFTER = (hoi.KDTree, hoi._query, model_module._kth_smallest)


class _Scipy:
    """The previous tree: cKDTree, leaves of 64, unbalanced, `workers` threads."""

    def __init__(self, points: np.ndarray, leafsize: int = 16) -> None:
        self.tree = cKDTree(points, leafsize=64, balanced_tree=False)


def _scipy_query(tree: _Scipy, points: np.ndarray, bound_m: float, workers: int):
    return tree.tree.query(points, k=1, distance_upper_bound=bound_m, workers=workers)


def _argpartition_kth(d: torch.Tensor, k: int) -> torch.Tensor:
    """The previous mask's cost: the k nearest by argpartition, scattered into a mask (here
    turned back into the k-th distance, which the new forward compares against)."""
    idx = torch.from_numpy(np.argpartition(d.numpy(), k - 1, axis=-1)[..., :k])
    picked = torch.zeros(d.shape, dtype=torch.bool).scatter_(2, idx, True)
    return d.masked_fill(~picked, float("-inf")).amax(dim=-1, keepdim=True)


def use(kind: str) -> None:
    hoi.KDTree, hoi._query, model_module._kth_smallest = (
        (_Scipy, _scipy_query, _argpartition_kth) if kind == "before" else AFTER)


def main(rounds: int) -> dict:
    jobs = service_requests(Path("data/scorer/v2/heldout"))
    model = model_module.load_model(model_module.SERVED_WEIGHTS)
    beta_diff = 0.0
    with torch.inference_mode():
        for hand, T, q, types, width_m, pts, nrm, q_pre in jobs:
            frames = hoi.grasp_frames(hand, types, width_m)
            out, beta = {}, {}
            for kind in ("before", "after"):
                use(kind)
                h = out[kind] = hoi.extract_hoi(hand, T, q, frames, pts, nrm,
                                                q_closing=hoi.squeeze_target(q, q_pre))
                beta[kind] = predict(model, h.channels(), h.mask, h.up_grasp, h.object_grasp,
                                     h.counts)
            for field in ("features", "mask", "counts", "closing"):
                assert np.array_equal(getattr(out["before"], field),
                                      getattr(out["after"], field))
            beta_diff = max(beta_diff, float(np.abs(beta["before"] - beta["after"]).max()))
    runs: dict[str, list[float]] = {}
    for r in range(rounds):
        for threads, concurrency in ((1, 1), (1, 2)):
            for kind in ("before", "after"):
                use(kind)
                rate = throughput(model, jobs, threads=threads,
                                  concurrency=concurrency)["candidates_per_s"]
                runs.setdefault(f"{kind} {threads}x{concurrency}", []).append(rate)
        print(f"round {r + 1}/{rounds}: " + ", ".join(f"{k} {v[-1]:,.0f}/s"
                                                    for k, v in runs.items()), flush=True)
    use("after")
    return {"requests": len(jobs), "candidates": int(sum(len(j[1]) for j in jobs)),
            "identical_contacts": True, "max_abs_beta_difference": beta_diff,
            "rounds": rounds,
            "median_candidates_per_s": {k: float(np.median(v)) for k, v in runs.items()},
            "candidates_per_s_runs": runs}


if __name__ == "__main__":
    result = main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
    Path(__file__).with_name("scorer_speed.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: result[k] for k in ("max_abs_beta_difference",
                                             "median_candidates_per_s")}, indent=2))
