"""Mode ``dynamic``: a plan, then a track session relayed between the robot and the tracker.

``TrackGrasp``'s first message is a cluttered or functional plan request; its answer is the
plan. The tracker is then given the planned object (its points in the plan's scene, and the
plan's views as W_0) and the grasps on it, and every later frame of the robot is forwarded to
the tracker, whose updates (g_t = T_0->t g_0) go back to the robot as they come.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator

import grpc
import numpy as np

from adavlg.codecs import InvalidArgumentError, to_ndarray
from adavlg.v1 import grasp_pb2, tracker_pb2
from services.gateway.backends import Backends
from services.gateway.history import SceneSnapshot

TRACKABLE_MODES = (grasp_pb2.GRASP_MODE_CLUTTERED, grasp_pb2.GRASP_MODE_FUNCTIONAL)


def check_start(first: grasp_pb2.TrackGraspRequest | None) -> grasp_pb2.PlanGraspRequest:
    if first is None or first.WhichOneof("message") != "start":
        raise InvalidArgumentError.single("start", "the first message of a TrackGrasp stream "
                                          "must be start (a cluttered or functional plan)")
    if first.start.mode not in TRACKABLE_MODES:
        raise InvalidArgumentError.single("start.mode", "tracking needs camera views: mode "
                                          "cluttered or functional")
    return first.start


def tracked_instance(plan: grasp_pb2.PlanGraspResponse) -> int:
    """The object the robot would pick: the grounded target, else the best grasp's."""
    if plan.HasField("target") and plan.target.instance_id > 0:
        return int(plan.target.instance_id)
    return int(plan.grasps[0].source.instance_id) if plan.grasps else 0


def track_init(start: grasp_pb2.PlanGraspRequest, plan: grasp_pb2.PlanGraspResponse,
               scene: SceneSnapshot) -> tracker_pb2.TrackInit | None:
    """The tracker's init for a plan: the tracked object's points, the plan's views as W_0,
    and the plan's grasps on that object (best first). None when there is nothing to track."""
    instance = tracked_instance(plan)
    points = np.asarray(scene.points_m, np.float32)[np.asarray(scene.instance_ids) == instance]
    grasps = [g for g in plan.grasps if g.source.instance_id == instance]
    if instance <= 0 or len(points) < 10 or not grasps:
        return None
    init = tracker_pb2.TrackInit(scene_id=plan.scene_id, instance_id=instance,
                                 reference_views=start.views, grasps=grasps)
    init.target.points_m.CopyFrom(to_ndarray(points, np.float32))
    init.target.instance_id = instance
    if start.HasField("workspace"):
        init.workspace.CopyFrom(start.workspace)
    if plan.HasField("target"):
        init.target.label = plan.target.object
    return init


async def relay(backends: Backends, init: tracker_pb2.TrackInit,
                frames: AsyncIterator[grasp_pb2.TrackGraspRequest],
                metadata: tuple[tuple[str, str], ...]) -> AsyncIterator[tracker_pb2.TrackResponse]:
    """The tracker's updates for the robot's frames (its own first answer, the state at
    t = 0, is the plan the robot already has). A bad message from the robot ends the stream
    with INVALID_ARGUMENT naming it; the tracker's errors pass through with their codes."""
    call = backends.tracker.Track(metadata=metadata)
    problem: list[BaseException] = []

    async def forward() -> None:
        try:
            await call.write(tracker_pb2.TrackRequest(init=init))
            index = 1
            async for req in frames:
                if req.WhichOneof("message") != "frame":
                    raise InvalidArgumentError.single(
                        f"messages[{index}]", "after start, every message must be a frame")
                await call.write(tracker_pb2.TrackRequest(frame=req.frame))
                index += 1
            await call.done_writing()
        except asyncio.CancelledError:
            raise
        except grpc.aio.AioRpcError:
            pass  # the tracker ended the call: its status is what the reader below raises
        except BaseException as exc:
            problem.append(exc)
            call.cancel()

    writer = asyncio.create_task(forward())
    try:
        first = True
        try:
            async for update in call:
                if first:
                    first = False
                    continue
                yield update
        except grpc.aio.AioRpcError as exc:
            if not (problem and exc.code() == grpc.StatusCode.CANCELLED):
                raise
        except asyncio.CancelledError:
            if not problem:
                raise
        if problem:
            raise problem[0]
    finally:
        writer.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await writer
        call.cancel()
