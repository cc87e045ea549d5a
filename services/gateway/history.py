"""Plan history: every plan the gateway answered, kept for replay and viewing.

SQLite holds each plan's metadata and response; its request and scene are files in
``<database>.blobs/`` beside it.

A record holds the request and response exactly as protobuf bytes (nothing a client sent is
re-encoded or lost), and the scene the plan saw (``SceneSnapshot``: the fused cloud in
cluttered mode, the object and scene points in interface mode), so ``GET /v1/grasps/{id}``
and its viewer work after the perception cache has moved on. The store keeps the newest
``keep`` records within ``max_bytes``; older ones are pruned on write.
"""

from __future__ import annotations

import io
import os
import sqlite3
import threading
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np

SCHEMA_VERSION = 1
SCHEMA = """
CREATE TABLE IF NOT EXISTS plans (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    request_id TEXT NOT NULL,
    created_unix_s REAL NOT NULL,
    hand TEXT NOT NULL,
    mode TEXT NOT NULL,
    n_grasps INTEGER NOT NULL,
    response_pb BLOB NOT NULL,
    blob_key TEXT NOT NULL,
    request_bytes INTEGER NOT NULL,
    scene_bytes INTEGER NOT NULL,
    size_bytes INTEGER NOT NULL
);
CREATE INDEX IF NOT EXISTS plans_request_id ON plans (request_id, seq);
"""
# The request (megabytes of views) and the scene live in files beside the database: freeing a
# multi-megabyte SQLite blob walks its overflow pages (~60 ms of CPU per pruned plan here),
# unlinking a file does not.
_BLOBS = ("request", "scene")
# A blob file without a row is an interrupted write; one this young may be another gateway's
# write in progress.
ORPHAN_AGE_S = 300.0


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
        # Uncompressed: zlib would cost ~20 ms of CPU per plan (the gateway shares two cores
        # with perception) to save ~0.25 MB beside a ~2.7 MB request.
        np.savez(buf, **arrays)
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
        self.blob_dir = self.path.with_name(self.path.name + ".blobs")
        self.keep = keep
        self.max_bytes = max_bytes
        self.blob_dir.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        # WAL: a reader (GET) never waits for a writer; another gateway may share the file.
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA busy_timeout=5000")
        # WAL + NORMAL: no fsync per plan; a power cut may lose the newest plans, never
        # corrupt the file (blob sizes are checked on read).
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._create_schema()
        self._remove_orphans()

    def _create_schema(self) -> None:
        """Check the file's schema version and create the table, in one transaction: a second
        gateway opening the same new file waits for it instead of seeing half a schema."""
        self._db.execute("BEGIN IMMEDIATE")
        try:
            version = self._db.execute("PRAGMA user_version").fetchone()[0]
            tables = self._db.execute("SELECT count(*) FROM sqlite_master WHERE name = 'plans'")
            if tables.fetchone()[0] and version != SCHEMA_VERSION:
                raise sqlite3.DatabaseError(
                    f"{self.path}: plan history schema {version}, this gateway reads "
                    f"{SCHEMA_VERSION}; move the file away to start afresh")
            for statement in filter(str.strip, SCHEMA.split(";")):
                self._db.execute(statement)
            self._db.execute(f"PRAGMA user_version={SCHEMA_VERSION}")
            self._db.execute("COMMIT")
        except BaseException:
            self._db.execute("ROLLBACK")
            self._db.close()
            raise

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def _blob(self, key: str, kind: str) -> Path:
        return self.blob_dir / f"{key}.{kind}"

    def put(self, record: PlanRecord) -> None:
        key = uuid.uuid4().hex
        blobs = {"request": record.request_pb, "scene": record.scene_npz}
        size = sum(len(b) for b in blobs.values()) + len(record.response_pb)
        try:
            for kind, data in blobs.items():
                tmp = self.blob_dir / f".{key}.{kind}.tmp"
                tmp.write_bytes(data)
                os.replace(tmp, self._blob(key, kind))
            with self._lock:
                self._db.execute("BEGIN IMMEDIATE")
                try:
                    self._db.execute(
                        "INSERT INTO plans (request_id, created_unix_s, hand, mode, n_grasps, "
                        "response_pb, blob_key, request_bytes, scene_bytes, size_bytes) "
                        "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                        (record.request_id, record.created_unix_s, record.hand, record.mode,
                         record.n_grasps, record.response_pb, key, len(record.request_pb),
                         len(record.scene_npz), size))
                    doomed = self._prune()
                    self._db.execute("COMMIT")
                except BaseException:
                    self._db.execute("ROLLBACK")
                    raise
        except BaseException:
            self._unlink(key)
            raise
        for old in doomed:
            self._unlink(old)

    def _prune(self) -> list[str]:
        """Drop the oldest records beyond ``keep`` or ``max_bytes`` (the newest always stays);
        their blob keys."""
        # Newest first, a running count and total of sizes: every record past either budget
        # goes, except the newest one.
        rows = self._db.execute(
            "SELECT seq, blob_key FROM (SELECT seq, blob_key, ROW_NUMBER() OVER w AS n, "
            "SUM(size_bytes) OVER w AS total FROM plans WINDOW w AS (ORDER BY seq DESC)) "
            "WHERE n > 1 AND (n > ? OR total > ?)", (self.keep, self.max_bytes)).fetchall()
        self._db.executemany("DELETE FROM plans WHERE seq = ?", [(seq,) for seq, _ in rows])
        return [key for _, key in rows]

    def _unlink(self, key: str) -> None:
        for kind in _BLOBS:
            self._blob(key, kind).unlink(missing_ok=True)
            (self.blob_dir / f".{key}.{kind}.tmp").unlink(missing_ok=True)

    def _remove_orphans(self) -> None:
        with self._lock:
            known = {k for (k,) in self._db.execute("SELECT blob_key FROM plans")}
        now = time.time()
        for f in self.blob_dir.iterdir():
            key = f.name.lstrip(".").split(".", 1)[0]
            try:
                if key not in known and now - f.stat().st_mtime > ORPHAN_AGE_S:
                    f.unlink(missing_ok=True)
            except OSError:  # another gateway removed it first
                continue

    def get(self, request_id: str) -> PlanRecord | None:
        """The newest plan answered under ``request_id`` (a client may reuse an id); None when
        there is none or its files are gone (pruned meanwhile, or lost in a crash)."""
        with self._lock:
            row = self._db.execute(
                "SELECT request_id, created_unix_s, hand, mode, n_grasps, response_pb, blob_key, "
                "request_bytes, scene_bytes FROM plans WHERE request_id = ? ORDER BY seq DESC "
                "LIMIT 1", (request_id,)).fetchone()
        if row is None:
            return None
        *fields, response_pb, key, request_bytes, scene_bytes = row
        try:
            request_pb = self._blob(key, "request").read_bytes()
            scene_npz = self._blob(key, "scene").read_bytes()
        except FileNotFoundError:
            return None
        if (len(request_pb), len(scene_npz)) != (request_bytes, scene_bytes):
            return None
        return PlanRecord(*fields, request_pb=request_pb, response_pb=response_pb,
                          scene_npz=scene_npz)

    def recent(self, limit: int = 20) -> list[PlanSummary]:
        """The newest plans first."""
        with self._lock:
            rows = self._db.execute(
                "SELECT request_id, created_unix_s, hand, mode, n_grasps, size_bytes FROM plans "
                "ORDER BY seq DESC LIMIT ?", (limit,)).fetchall()
        return [PlanSummary(*r) for r in rows]
