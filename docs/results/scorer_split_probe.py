"""ScorerService's own path (decode, HOI, model, encode) with the part pool off and on, taking
turns (docs/results/scorer_speed.md, "A lone request split over the idle core"): the 24
held-out requests of `bench scorer`, one at a time, as one robot sends them. From the
repository root: ``python docs/results/scorer_split_probe.py [ROUNDS]``.
"""

from __future__ import annotations

import asyncio
import sys
import time
from pathlib import Path

import numpy as np

from adavlg.codecs import matrix_to_pose, to_ndarray
from adavlg.v1 import scorer_pb2, types_pb2
from services.scorer.bench import service_requests
from services.scorer.scoring import PartScheduler
from services.scorer.server import ScorerServicer


def requests() -> list[scorer_pb2.ScoreRequest]:
    out = []
    for hand, T, q, types, width_m, pts, nrm, _ in service_requests(
            Path("data/scorer/v2/heldout")):
        r = scorer_pb2.ScoreRequest(hand=hand.name)
        r.object.points_m.CopyFrom(to_ndarray(pts.astype(np.float32)))
        r.object.normals.CopyFrom(to_ndarray(nrm.astype(np.float32)))
        for k in range(len(T)):
            r.candidates.append(types_pb2.HandGrasp(
                hand=hand.name, grasp_type=types[k], width_m=float(width_m[k]),
                base_pose=matrix_to_pose(T[k]), joint_names=hand.joint_names,
                joint_positions=q[k].tolist()))
        out.append(r)
    return out


def main(rounds: int = 4) -> None:
    reqs = requests()
    servicer = ScorerServicer()
    asyncio.run(servicer.load())
    ms: dict[int, list[float]] = {1: [], 2: []}
    for _ in range(rounds):
        for workers in ms:
            servicer.parts = PartScheduler(workers)
            t0 = time.perf_counter()
            for r in reqs:
                servicer._score(r)
            ms[workers].append(1000 * (time.perf_counter() - t0) / len(reqs))
            servicer.parts.shutdown()
    per_request = sum(len(r.candidates) for r in reqs) / len(reqs)
    for workers, v in ms.items():
        print(f"pool of {workers}: {np.median(v):.0f} ms per request (median of {rounds}; "
              f"{', '.join(f'{x:.0f}' for x in v)}), {per_request:.0f} candidates per request")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:2]))
