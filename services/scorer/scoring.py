"""HOI + decision model over one request's candidates, split across the idle cores.

The gateway sends one Score call per object, so a robot waiting on one request would leave all
but one core idle: HOI and model work on one candidate at a time, independently of the others.
`PartScheduler` gives a request as many interleaved parts as there are workers per request in
flight; `score_candidates` runs them on its pool (pykdtree and torch release the GIL) and puts
the results back in request order. Under load (as many requests in flight as workers) every
request runs whole, as before: splitting then only adds overhead.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager

import numpy as np

from services.hands.model import HandModel
from services.scorer.hoi import extract_hoi
from services.scorer.model import DecisionModel
from services.scorer.train import predict

# Fewer candidates than this per part cost more in per-call overhead than they save.
MIN_PART_CANDIDATES = 64


class PartScheduler:
    """A pool of ``workers`` threads shared by every request, and how many parts the next
    request may use: the workers' share of the requests now in flight (itself included)."""

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ValueError(f"workers must be at least 1, not {workers}")
        self.workers = workers
        self.pool = ThreadPoolExecutor(workers, thread_name_prefix="scorer-part") \
            if workers > 1 else None
        self._in_flight = 0
        self._lock = threading.Lock()

    @contextmanager
    def request(self) -> Iterator[int]:
        """The parts this request may be split into, for as long as it runs."""
        with self._lock:
            self._in_flight += 1
            parts = max(1, self.workers // self._in_flight)
        try:
            yield parts
        finally:
            with self._lock:
                self._in_flight -= 1

    def shutdown(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True)


def score_candidates(model: DecisionModel, hand: HandModel, T_world_base: np.ndarray,
                     q_full: np.ndarray, T_base_grasp: np.ndarray,
                     object_points_m: np.ndarray, object_normals: np.ndarray,
                     q_closing: np.ndarray | None = None, workers: int = 1,
                     parts: int = 1, scheduler: PartScheduler | None = None,
                     ) -> tuple[np.ndarray, np.ndarray]:
    """beta (float32 [K]) and |X| (int32 [K]) of K candidates against one object cloud
    (world frame), as `extract_hoi` + `predict`. With a ``scheduler`` and ``parts`` > 1 the
    candidates are dealt out in turn to up to ``parts`` parts of at least
    `MIN_PART_CANDIDATES` (dealt, not cut in blocks: a block of the mapper's ranking touches
    the object more or less than another, and the slowest part sets the time), scored on the
    scheduler's pool. beta matches the unsplit result to float32 rounding."""
    K = len(T_world_base)

    def part(idx: np.ndarray | slice) -> tuple[np.ndarray, np.ndarray]:
        hoi = extract_hoi(hand, T_world_base[idx], q_full[idx], T_base_grasp[idx],
                          object_points_m, object_normals, workers=workers,
                          max_contacts=model.config.max_contacts,
                          q_closing=None if q_closing is None else q_closing[idx])
        beta = predict(model, hoi.channels(), hoi.mask, hoi.up_grasp, hoi.object_grasp,
                       hoi.counts)
        return beta, hoi.counts

    n = min(parts, K // MIN_PART_CANDIDATES)
    if scheduler is None or scheduler.pool is None or n < 2:
        return part(slice(None))
    idxs = [np.arange(p, K, n) for p in range(n)]
    beta = np.zeros(K, np.float32)
    counts = np.zeros(K, np.int32)
    for idx, (b, c) in zip(idxs, scheduler.pool.map(part, idxs), strict=True):
        beta[idx], counts[idx] = b, c
    return beta, counts
