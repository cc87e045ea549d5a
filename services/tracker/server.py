"""TrackerService servicer: decode the init and frames, run ``core.Tracker``, encode updates.

Frames are read as they arrive and only the newest waiting one is processed (the others are
counted as ``dropped_frames``), so a slow frame never makes later updates lag the camera.
"""

from __future__ import annotations

import asyncio
import hashlib
import threading
import time
from collections import OrderedDict
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, replace

import grpc
import numpy as np
from google.protobuf.timestamp_pb2 import Timestamp

from adavlg.codecs import (
    InvalidArgumentError,
    from_ndarray,
    is_set,
    matrix_to_pose,
    poses_to_matrices,
)
from adavlg.v1 import tracker_pb2 as pb
from adavlg.v1 import tracker_pb2_grpc as pb_grpc
from adavlg.v1 import types_pb2
from services.perception.features import Backbone, make_backbone
from services.perception.fusion import DEFAULT_WORKSPACE_M
from services.perception.views import decode_views, decode_workspace
from services.runtime.config import env_int
from services.runtime.interceptors import current_request_id
from services.runtime.server import ServiceDefinition
from services.tracker.core import (
    Frame,
    Tracker,
    TrackerOptions,
    TrackState,
    TrackTarget,
    TrackUpdate,
    move_grasps,
)

MAX_TARGET_POINTS = 200_000
MAX_GRASPS = 1_000
_STATE = {TrackState.INITIALIZED: pb.TRACK_STATE_INITIALIZED,
          TrackState.TRACKING: pb.TRACK_STATE_TRACKING, TrackState.LOST: pb.TRACK_STATE_LOST,
          TrackState.REACQUIRED: pb.TRACK_STATE_REACQUIRED}


def _now() -> Timestamp:
    ts = Timestamp()
    ts.GetCurrentTime()
    return ts


def decode_target(init: pb.TrackInit, dim: int) -> tuple[np.ndarray, np.ndarray | None]:
    """init.target -> points [N, 3] and descriptors [N, dim] (None when not sent)."""
    if not init.HasField("target") or not is_set(init.target.points_m):
        field = "init.target.points_m"
        if init.scene_id:
            raise InvalidArgumentError.single(field, "required: the tracker is given the "
                                              "target's points; a scene_id is resolved by the "
                                              "gateway's TrackGrasp")
        raise InvalidArgumentError.single(field, "required: the target's points at t = 0")
    points = from_ndarray(init.target.points_m, "init.target.points_m", dtypes=("float32",),
                          shape=(None, 3))
    if not 10 <= len(points) <= MAX_TARGET_POINTS:
        raise InvalidArgumentError.single("init.target.points_m",
                                          f"needs 10 to {MAX_TARGET_POINTS} points, "
                                          f"got {len(points)}")
    if not is_set(init.target.descriptors):
        return np.array(points, np.float32), None
    desc = from_ndarray(init.target.descriptors, "init.target.descriptors", dtypes=("float32",),
                        shape=(len(points), dim))
    return np.array(points, np.float32), np.array(desc, np.float32)


def init_workspace(init: pb.TrackInit) -> tuple[np.ndarray, np.ndarray]:
    """The crop of every frame: the plan's workspace, else the server default."""
    if not init.HasField("workspace"):
        return DEFAULT_WORKSPACE_M
    return decode_workspace(init.workspace, "init.workspace")


def decode_grasps(grasps: list[types_pb2.HandGrasp]) -> tuple[np.ndarray, np.ndarray]:
    """Base and pre-grasp poses [G, 4, 4] of g_0 (the pre-grasp is the base when unset)."""
    if len(grasps) > MAX_GRASPS:
        raise InvalidArgumentError.single("init.grasps", f"at most {MAX_GRASPS} grasps")
    base = poses_to_matrices([g.base_pose for g in grasps], "init.grasps[{}].base_pose")
    pre = poses_to_matrices([g.pregrasp_pose if g.HasField("pregrasp_pose") else g.base_pose
                             for g in grasps], "init.grasps[{}].pregrasp_pose")
    return base, pre


class FrameCache:
    """Prepared frames by the hash of their views: sessions tracking several objects of one
    camera stream share the fusion and the backbone pass of each frame (the first session
    to ask computes it, the others wait for it)."""

    def __init__(self, max_entries: int = 4) -> None:
        self.max_entries = max_entries
        self._frames: OrderedDict[bytes, Frame] = OrderedDict()
        self._busy: dict[bytes, threading.Lock] = {}
        self._lock = threading.Lock()

    @staticmethod
    def key(views: list[types_pb2.CameraView],
            workspace: tuple[np.ndarray, np.ndarray]) -> bytes:
        """The views' bytes and the crop their points were taken with."""
        h = hashlib.blake2b(np.concatenate(workspace).astype(np.float64).tobytes(),
                            digest_size=16)
        for v in views:
            h.update(v.SerializeToString(deterministic=True))
        return h.digest()

    def get(self, key: bytes, make: Callable[[], Frame]) -> Frame:
        with self._lock:
            lock = self._busy.setdefault(key, threading.Lock())
        with lock:
            with self._lock:
                frame = self._frames.get(key)
                if frame is not None:
                    self._frames.move_to_end(key)
                    return frame
            try:
                frame = make()
            except BaseException:
                with self._lock:
                    self._busy.pop(key, None)
                raise
            with self._lock:
                self._frames[key] = frame
                while len(self._frames) > self.max_entries:
                    old, _ = self._frames.popitem(last=False)
                    self._busy.pop(old, None)
            return frame


@dataclass
class Session:
    """One Track stream: the tracker, g_0, and what is needed to answer a frame."""

    tracker: Tracker | None  # None until r_0 is known (no descriptors, no reference views)
    points_m: np.ndarray
    grasps: list[types_pb2.HandGrasp]
    T_base_0: np.ndarray
    T_pregrasp_0: np.ndarray
    backbone: Backbone
    options: TrackerOptions
    frames: FrameCache

    def response(self, seq: int, update: TrackUpdate | None, dropped: int,
                 frame_ms: float) -> pb.TrackResponse:
        T = np.eye(4) if update is None else update.T_0_t
        state = pb.TRACK_STATE_INITIALIZED if update is None else _STATE[update.state]
        out = pb.TrackResponse(request_id=current_request_id(), seq=seq, state=state,
                               object_motion=matrix_to_pose(T),
                               confidence=1.0 if update is None else update.confidence,
                               dropped_frames=dropped, stamp=_now())
        base, pre = move_grasps(T, self.T_base_0), move_grasps(T, self.T_pregrasp_0)
        for g, Tb, Tp in zip(self.grasps, base, pre, strict=True):
            moved = out.grasps.add()
            moved.CopyFrom(g)
            moved.base_pose.CopyFrom(matrix_to_pose(Tb))
            if g.HasField("pregrasp_pose"):
                moved.pregrasp_pose.CopyFrom(matrix_to_pose(Tp))
        if update is not None:
            out.timings.stage_ms.update(update.stage_ms)
        out.timings.stage_ms["frame"] = frame_ms
        return out

    def step(self, frame: pb.TrackFrame, dropped: int, field: str) -> pb.TrackResponse:
        t0 = time.perf_counter()
        stamp_s = (frame.stamp.seconds + frame.stamp.nanos * 1e-9
                   if frame.HasField("stamp") else time.monotonic())
        if self.tracker is None:
            # No r_0 was given: this frame is t = 0 (the client said so by sending none).
            self.tracker = Tracker.from_reference(
                self.points_m, decode_views(list(frame.views), f"{field}.views"),
                self.backbone, self.options)
            return self.response(frame.seq, None, dropped, (time.perf_counter() - t0) * 1000)
        tracker = self.tracker
        # Identical bytes were validated when first decoded: a cache hit needs no decoding.
        key = FrameCache.key(list(frame.views), self.options.workspace)
        prepared = self.frames.get(key, lambda: tracker.observe(
            decode_views(list(frame.views), f"{field}.views"), self.backbone))
        if tracker.table is None:
            tracker.table = prepared.table
        update = tracker.update(prepared, stamp_s)
        return self.response(frame.seq, update, dropped, (time.perf_counter() - t0) * 1000)


class TrackerServicer(pb_grpc.TrackerServiceServicer):
    def __init__(self) -> None:
        self.backbone: Backbone | None = None
        self.options = TrackerOptions(iterations=env_int("ADAVLG_TRACKER_ITERATIONS", 30))
        self.frames = FrameCache()

    async def load(self) -> None:
        import torch

        torch.set_num_threads(env_int("ADAVLG_TORCH_THREADS", 1))
        # The perception service's backbone settings (ADAVLG_PERCEPTION_BACKBONE, _SCALE):
        # descriptors a client took from Perceive live in the same feature space.
        self.backbone = await asyncio.to_thread(make_backbone)
        await asyncio.to_thread(self.backbone, np.zeros((1, 240, 320, 3), np.uint8))

    def _start(self, init: pb.TrackInit) -> Session:
        assert self.backbone is not None, "load() runs before the first call"
        points, desc = decode_target(init, self.backbone.dim)
        base, pre = decode_grasps(list(init.grasps))
        options = replace(self.options, workspace=init_workspace(init))
        tracker = None
        if desc is not None:
            tracker = Tracker(TrackTarget(points, desc), options)
        elif init.reference_views:
            tracker = Tracker.from_reference(
                points, decode_views(list(init.reference_views), "init.reference_views"),
                self.backbone, options)
        return Session(tracker, points, list(init.grasps), base, pre, self.backbone,
                       options, self.frames)

    async def Track(self, request_iterator: AsyncIterator[pb.TrackRequest],
                    context: grpc.aio.ServicerContext) -> AsyncIterator[pb.TrackResponse]:
        first = await anext(aiter(request_iterator), None)
        if first is None or first.WhichOneof("message") != "init":
            raise InvalidArgumentError.single("init", "the first message of a Track stream "
                                              "must be init (the target and its grasps)")
        session = await asyncio.to_thread(self._start, first.init)
        yield session.response(0, None, 0, 0.0)

        latest: list[pb.TrackFrame] = []
        dropped = 0
        arrived = asyncio.Event()
        ended = False
        error: list[BaseException] = []

        async def read() -> None:
            nonlocal dropped, ended
            try:
                index = 1
                async for req in request_iterator:
                    if req.WhichOneof("message") != "frame":
                        raise InvalidArgumentError.single(
                            f"messages[{index}]", "after init, every message must be a frame")
                    if latest:
                        dropped += 1  # superseded before it was processed
                        latest.clear()
                    latest.append(req.frame)
                    index += 1
                    arrived.set()
            except BaseException as exc:  # surfaced by the loop below
                error.append(exc)
            finally:
                ended = True
                arrived.set()

        reader = asyncio.create_task(read())
        try:
            while True:
                await arrived.wait()
                arrived.clear()
                if error:
                    raise error[0]
                if not latest:
                    if ended:
                        return
                    continue
                frame = latest.pop()
                lost, dropped = dropped, 0
                yield await asyncio.to_thread(session.step, frame, lost,
                                              f"frame(seq={frame.seq})")
                if latest or ended:
                    arrived.set()
        finally:
            reader.cancel()


def definition() -> ServiceDefinition:
    servicer = TrackerServicer()
    return ServiceDefinition("tracker", servicer, pb_grpc.add_TrackerServiceServicer_to_server,
                             load=servicer.load)

