"""Plan history: every plan the gateway answered, persisted in SQLite for replay and viewing.

A record holds the request and response exactly as protobuf bytes (nothing a client sent is
re-encoded or lost), and the scene the plan saw (``SceneSnapshot``: the fused cloud in
cluttered mode, the object and scene points in interface mode), so ``GET /v1/grasps/{id}``
and its viewer work after the perception cache has moved on. The store keeps the newest
``keep`` records within ``max_bytes``; older ones are pruned on write.
"""

from __future__ import annotations

import io
import sqlite3
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

SCHEMA = """
CREATE TABLE IF NOT EXISTS plans (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    request_id TEXT NOT NULL,
    created_unix_s REAL NOT NULL,
    hand TEXT NOT NULL,
    mode TEXT NOT NULL,
    n_grasps INTEGER NOT NULL,
    request_pb BLOB NOT NULL,
    response_pb BLOB NOT NULL,
    scene_npz BLOB NOT NULL,
    size_bytes INTEGER NOT NULL
);
CREATE INDEX IF NOT EXISTS plans_request_id ON plans (request_id, seq);
"""


@dataclass(frozen=True)
class SceneSnapshot:
    """The points a plan was made on, world frame.

    points_m float32 [N, 3] metres; colors uint8 [N, 3] RGB or None; instance_ids int32 [N]
    (0 = table/background); target_ids: the instances the grasps were planned on.
    """

    points_m: np.ndarray
    colors: np.ndarray | None
    instance_ids: np.ndarray
    target_ids: tuple[int, ...]

    def to_npz(self) -> bytes:
        buf = io.BytesIO()
        arrays = {"points_m": np.asarray(self.points_m, np.float32).reshape(-1, 3),
                  "instance_ids": np.asarray(self.instance_ids, np.int32).reshape(-1),
                  "target_ids": np.asarray(self.target_ids, np.int64)}
        if self.colors is not None:
            arrays["colors"] = np.asarray(self.colors, np.uint8).reshape(-1, 3)
        np.savez_compressed(buf, **arrays)
        return buf.getvalue()

    @classmethod
    def from_npz(cls, data: bytes) -> SceneSnapshot:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            return cls(points_m=z["points_m"], instance_ids=z["instance_ids"],
                       colors=z["colors"] if "colors" in z.files else None,
                       target_ids=tuple(int(t) for t in z["target_ids"]))


@dataclass(frozen=True)
class PlanRecord:
    request_id: str
    created_unix_s: float
    hand: str
    mode: str
    n_grasps: int
    request_pb: bytes
    response_pb: bytes
    scene_npz: bytes


@dataclass(frozen=True)
class PlanSummary:
    request_id: str
    created_unix_s: float
    hand: str
    mode: str
    n_grasps: int
    size_bytes: int


class PlanHistory:
    """A bounded SQLite store of plans; thread-safe (the gateway calls it from worker threads)."""

    def __init__(self, path: Path, keep: int = 100, max_bytes: int = 256 * 1024 * 1024) -> None:
        if keep < 1:
            raise ValueError(f"keep must be >= 1, got {keep}")
        if max_bytes < 1:
            raise ValueError(f"max_bytes must be >= 1, got {max_bytes}")
        self.path = Path(path)
        self.keep = keep
        self.max_bytes = max_bytes
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        # WAL: a reader (GET) never waits for a writer; another gateway may share the file.
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA busy_timeout=5000")
        self._db.executescript(SCHEMA)

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def put(self, record: PlanRecord) -> None:
        size = len(record.request_pb) + len(record.response_pb) + len(record.scene_npz)
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                self._db.execute(
                    "INSERT INTO plans (request_id, created_unix_s, hand, mode, n_grasps, "
                    "request_pb, response_pb, scene_npz, size_bytes) "
                    "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                    (record.request_id, record.created_unix_s, record.hand, record.mode,
                     record.n_grasps, record.request_pb, record.response_pb, record.scene_npz,
                     size))
                self._prune()
                self._db.execute("COMMIT")
            except BaseException:
                self._db.execute("ROLLBACK")
                raise

    def _prune(self) -> None:
        """Drop the oldest records beyond ``keep`` or ``max_bytes`` (the newest always stays)."""
        self._db.execute("DELETE FROM plans WHERE seq <= (SELECT seq FROM plans ORDER BY seq "
                         "DESC LIMIT 1 OFFSET ?)", (self.keep,))
        # Newest first, a running total of sizes: every record whose total passes the budget
        # goes, except the newest one.
        self._db.execute(
            "DELETE FROM plans WHERE seq IN (SELECT seq FROM (SELECT seq, SUM(size_bytes) OVER "
            "(ORDER BY seq DESC) AS total FROM plans) WHERE total > ? AND seq < (SELECT "
            "MAX(seq) FROM plans))", (self.max_bytes,))

    def get(self, request_id: str) -> PlanRecord | None:
        """The newest plan answered under ``request_id`` (a client may reuse an id)."""
        with self._lock:
            row = self._db.execute(
                "SELECT request_id, created_unix_s, hand, mode, n_grasps, request_pb, "
                "response_pb, scene_npz FROM plans WHERE request_id = ? ORDER BY seq DESC "
                "LIMIT 1", (request_id,)).fetchone()
        return PlanRecord(*row) if row else None

    def recent(self, limit: int = 20) -> list[PlanSummary]:
        """The newest plans first."""
        with self._lock:
            rows = self._db.execute(
                "SELECT request_id, created_unix_s, hand, mode, n_grasps, size_bytes FROM plans "
                "ORDER BY seq DESC LIMIT ?", (limit,)).fetchall()
        return [PlanSummary(*r) for r in rows]

