"""The decision model's forward before and after the second 2026-12-18 speed change, taking
turns pass by pass in one process so that the machine's drift hits both alike.

*before*: `services/scorer/model.py` as of ``BEFORE`` (read from git), heads of 8 + 1
channels with a boolean mask, the context copied to every contact; *after*: the working
tree's, heads zero-padded to 12 channels with an additive float mask, the context entering
the first layer once per candidate. Both load the served weights. Checks first that beta
agrees to float rounding on the same HOI (the HOI code is the same for both).

    python docs/results/scorer_model_speed_probe.py [rounds]   (default 5; writes
    scorer_model_speed.json)
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

import services.scorer.model as after
from services.scorer.bench import service_requests, throughput
from services.scorer.hoi import extract_hoi, grasp_frames
from services.scorer.train import predict

BEFORE = "653b69f"  # the last commit with the previous forward


def _module_at(commit: str) -> object:
    source = subprocess.run(["git", "show", f"{commit}:services/scorer/model.py"],
                            check=True, capture_output=True, text=True).stdout
    path = Path(tempfile.mkdtemp()) / "model_before.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("model_before", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["model_before"] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def main(rounds: int) -> dict:
    jobs = service_requests(Path("data/scorer/v2/heldout"))
    models = {"before": _module_at(BEFORE).load_model(after.SERVED_WEIGHTS),
              "after": after.load_model(after.SERVED_WEIGHTS)}
    torch.set_num_threads(1)
    hois = [extract_hoi(hand, T, q, grasp_frames(hand, types, width_m), pts, nrm)
            for hand, T, q, types, width_m, pts, nrm, _ in jobs]
    beta_diff, flips = 0.0, 0
    model_ms: dict[str, list[float]] = {"before": [], "after": []}
    with torch.inference_mode():
        beta = {kind: [predict(m, h.channels(), h.mask, h.up_grasp, h.object_grasp, h.counts)
                       for h in hois] for kind, m in models.items()}
        for b0, b1 in zip(beta["before"], beta["after"], strict=True):
            beta_diff = max(beta_diff, float(np.abs(b0 - b1).max()))
            flips += int(((b0 > 0.5) != (b1 > 0.5)).sum())
        for _ in range(rounds):  # the model stage alone, one request at a time
            for kind, m in models.items():
                t0 = time.perf_counter()
                for h in hois:
                    predict(m, h.channels(), h.mask, h.up_grasp, h.object_grasp, h.counts)
                model_ms[kind].append((time.perf_counter() - t0) * 1e3 / len(hois))
    runs: dict[str, list[float]] = {}
    for r in range(rounds):
        for threads, concurrency in ((1, 1), (1, 2)):
            for kind, m in models.items():
                rate = throughput(m, jobs, threads=threads,
                                  concurrency=concurrency)["candidates_per_s"]
                runs.setdefault(f"{kind} {threads}x{concurrency}", []).append(rate)
        print(f"round {r + 1}/{rounds}: " + ", ".join(f"{k} {v[-1]:,.0f}/s"
                                                    for k, v in runs.items()), flush=True)
    return {"before": BEFORE, "requests": len(jobs),
            "candidates": int(sum(len(j[1]) for j in jobs)),
            "max_abs_beta_difference": beta_diff, "decisions_changed_at_0_5": flips,
            "rounds": rounds,
            "median_model_ms_per_request": {k: float(np.median(v)) for k, v in model_ms.items()},
            "median_candidates_per_s": {k: float(np.median(v)) for k, v in runs.items()},
            "model_ms_per_request_runs": model_ms, "candidates_per_s_runs": runs}


if __name__ == "__main__":
    result = main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
    Path(__file__).with_name("scorer_model_speed.json").write_text(
        json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: result[k] for k in (
        "max_abs_beta_difference", "decisions_changed_at_0_5", "median_model_ms_per_request",
        "median_candidates_per_s")}, indent=2))
