"""Plans kept for replay: the recorder both front ends (HTTP and gRPC) plan through, and the
viewer page of a kept plan.

A plan is written to the history in the background so persistence adds no latency to the
answer; a read of a plan still being written waits for that write, so a client that asks
right after its POST finds it. A failed write is logged and never fails the plan.
"""

from __future__ import annotations

import asyncio
import sqlite3
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from adavlg.codecs import poses_to_matrices, vec3_to_array
from adavlg.v1 import grasp_pb2, types_pb2
from services.gateway import checks
from services.gateway.history import PlanHistory, PlanRecord, PlanSummary, SceneSnapshot
from services.gateway.orchestrator import GraspPlanner
from services.gateway.schemas import PlanGraspOut
from services.gateway.viewer import ViewerGrasp, viewer_html
from services.runtime.config import ConfigError, env_int, env_str
from services.runtime.errors import NotFoundError
from services.runtime.logs import get_logger
from services.runtime.metrics import PLAN_WRITE_LATENCY, PLANS_KEPT

if TYPE_CHECKING:
    from services.hands.model import HandModel

_log = get_logger("adavlg.gateway.history")
DEFAULT_HISTORY_PATH = ".adavlg/gateway/plans.sqlite3"
# Writes queued at most; beyond, a plan is answered but not kept (counted as dropped).
MAX_PENDING_WRITES = 8
# Hand models the viewer keeps built, by their URDF + spec text.
_HAND_CACHE_SIZE = 16


def history_from_env() -> PlanHistory | None:
    """ADAVLG_GATEWAY_HISTORY (SQLite path; empty = off), _KEEP (plans), _MAX_MB."""
    path = env_str("ADAVLG_GATEWAY_HISTORY", DEFAULT_HISTORY_PATH)
    if not path:
        return None
    keep = env_int("ADAVLG_GATEWAY_HISTORY_KEEP", 100)
    max_mb = env_int("ADAVLG_GATEWAY_HISTORY_MAX_MB", 256)
    try:
        return PlanHistory(Path(path).expanduser(), keep=keep, max_bytes=max_mb * 1024 * 1024)
    except ValueError as exc:
        raise ConfigError(f"ADAVLG_GATEWAY_HISTORY_KEEP / _MAX_MB: {exc}") from exc
    except (OSError, sqlite3.Error) as exc:
        raise ConfigError(f"ADAVLG_GATEWAY_HISTORY={path!r}: cannot open the plan history "
                          f"({exc}); set another file, or an empty value to turn it off") from exc


class PlanRecorder:
    """Plans through the planner and keeps every answered plan in the history (when on)."""

    def __init__(self, planner: GraspPlanner, history: PlanHistory | None,
                 max_pending: int = MAX_PENDING_WRITES) -> None:
        self.planner = planner
        self.history = history
        self.max_pending = max_pending
        # One writer thread: writes queue behind each other, never behind reads or viewers.
        self._writer = ThreadPoolExecutor(max_workers=1, thread_name_prefix="plan-history")
        self._pending: dict[str, asyncio.Future[None]] = {}
        self._in_flight: set[asyncio.Future[None]] = set()

    async def plan(self, request: grasp_pb2.PlanGraspRequest) -> grasp_pb2.PlanGraspResponse:
        return (await self.plan_with_scene(request))[0]

    async def plan_with_scene(self, request: grasp_pb2.PlanGraspRequest,
                              ) -> tuple[grasp_pb2.PlanGraspResponse, SceneSnapshot]:
        response, scene = await self.planner.plan_with_scene(request)
        if self.history is not None:
            self._keep(self.history, request, response, scene)
        return response, scene

    def _keep(self, history: PlanHistory, request: grasp_pb2.PlanGraspRequest,
              response: grasp_pb2.PlanGraspResponse, scene: SceneSnapshot) -> None:
        request_id, created_unix_s = response.request_id, time.time()

        def write() -> None:  # serialising a few MB of views is worth keeping off the loop
            with PLAN_WRITE_LATENCY.time():
                history.put(PlanRecord(
                    request_id=request_id, created_unix_s=created_unix_s, hand=request.hand,
                    mode=checks.MODE_NAMES.get(response.mode, "unspecified"),
                    n_grasps=len(response.grasps), request_pb=request.SerializeToString(),
                    response_pb=response.SerializeToString(), scene_npz=scene.to_npz()))

        if len(self._in_flight) >= self.max_pending:
            # Each queued write holds its request (up to the body limit) in memory: under a
            # burst, answering matters more than keeping.
            PLANS_KEPT.labels(result="dropped").inc()
            _log.warning("plan not kept: the history writer is behind", request_id=request_id,
                         pending=len(self._in_flight))
            return
        task = asyncio.get_running_loop().run_in_executor(self._writer, write)
        self._pending[request_id] = task
        self._in_flight.add(task)
        task.add_done_callback(lambda t: self._written(request_id, t))

    def _written(self, request_id: str, task: asyncio.Future[None]) -> None:
        self._in_flight.discard(task)
        if self._pending.get(request_id) is task:
            del self._pending[request_id]
        if not task.cancelled() and task.exception() is not None:
            PLANS_KEPT.labels(result="failed").inc()
            _log.warning("plan not kept in the history", request_id=request_id,
                         error=repr(task.exception()))
        elif not task.cancelled():
            PLANS_KEPT.labels(result="ok").inc()

    async def get(self, request_id: str) -> PlanRecord | None:
        if self.history is None:
            return None
        pending = self._pending.get(request_id)
        if pending is not None:
            # wait(), not gather(): a reader that gives up (deadline, shutdown) must not
            # cancel the write it waits for.
            await asyncio.wait({pending})
        return await asyncio.to_thread(self.history.get, request_id)

    async def require(self, request_id: str) -> PlanRecord:
        """The kept plan, or NotFoundError saying why there is none (HTTP 404)."""
        if self.history is None:
            raise NotFoundError("the plan history is off (ADAVLG_GATEWAY_HISTORY is empty)")
        record = await self.get(request_id)
        if record is None:
            raise NotFoundError(f"no plan {request_id!r} in the history (it keeps the newest "
                                f"{self.history.keep}; see GET /v1/grasps)")
        return record

    async def recent(self, limit: int) -> list[PlanSummary]:
        if self.history is None:
            return []
        return await asyncio.to_thread(self.history.recent, limit)

    async def close(self) -> None:
        """Finish the writes in flight, then close the store."""
        if self._in_flight:
            await asyncio.wait(set(self._in_flight))
        # The writer thread itself, should a write have been cancelled from the loop's side.
        await asyncio.to_thread(self._writer.shutdown, wait=True)
        if self.history is not None:
            self.history.close()


class HandModels:
    """Hand models built from the mapper's URDF + spec text (only the viewer needs one, so
    torch and the kinematics load on first use, not at gateway start). Thread-safe: viewers
    render in worker threads, and a model is built once."""

    def __init__(self) -> None:
        self._models: dict[tuple[str, str], HandModel] = {}
        self._lock = threading.Lock()

    def get(self, urdf_text: str, spec_text: str) -> HandModel:
        key = (urdf_text, spec_text)  # a hand re-registered under its name is another key
        with self._lock:
            model = self._models.get(key)
            if model is None:
                from services.hands.model import model_from_text

                model = model_from_text(urdf_text, spec_text, Path("."), with_tables=False)
                if len(self._models) >= _HAND_CACHE_SIZE:
                    self._models.pop(next(iter(self._models)))
                self._models[key] = model
            return model


def viewer_grasps(model: HandModel | None, grasps: list[types_pb2.HandGrasp],
                  ) -> list[ViewerGrasp]:
    """Grasps with the hand's surface samples at their pose (world frame); without a model
    (the hand is no longer served) only their frames and approach are drawn."""
    if not grasps:
        return []
    T = poses_to_matrices([g.base_pose for g in grasps], "grasps[{}].base_pose")
    if model is None:
        points_world = np.zeros((len(grasps), 0, 3))
    else:
        q = np.zeros((len(grasps), len(model.joint_names)))
        for i, g in enumerate(grasps):
            # The response names its joints; the model's order may differ.
            by_name = dict(zip(g.joint_names, g.joint_positions, strict=True))
            q[i] = [by_name.get(n, 0.0) for n in model.joint_names]
        points_base, _, _ = model.surface_points_at(q)
        points_world = np.einsum("nij,npj->npi", T[:, :3, :3], points_base) + T[:, None, :3, 3]
    return [ViewerGrasp(rank=i + 1, grasp_type=g.grasp_type, score=float(g.score),
                        contact_count=int(g.contact_count),
                        hand_points_m=points_world[i].astype(np.float32), T_world_hand=T[i],
                        contact_point_m=vec3_to_array(g.source.contact_point_m),
                        approach=vec3_to_array(g.source.approach))
            for i, g in enumerate(grasps)]


def plan_facts(record: PlanRecord, plan: PlanGraspOut) -> dict[str, str]:
    facts = {"request id": record.request_id,
             "planned at (UTC)": time.strftime("%Y-%m-%d %H:%M:%S",
                                               time.gmtime(record.created_unix_s)),
             "hand": record.hand, "mode": plan.mode, "ranking": plan.ranking,
             "scorer model": plan.scorer_model_version or "none",
             "grasps": str(len(plan.grasps)),
             "candidates generated / rejected":
                 f"{plan.candidates_generated} / {plan.candidates_rejected}",
             "total": f"{plan.timings.total_ms:.0f} ms"}
    for stage, ms in plan.timings.stage_ms.items():
        facts[f"  {stage}"] = f"{ms:.0f} ms"
    if plan.empty_reason:
        facts["why no grasps"] = plan.empty_reason
    return facts


def render_viewer(record: PlanRecord, model: HandModel | None, top: int,
                  note: str = "") -> str:
    """The viewer page of a kept plan, its best ``top`` grasps drawn; ``note`` says why the
    hand is not drawn when ``model`` is None."""
    response = grasp_pb2.PlanGraspResponse.FromString(record.response_pb)
    scene = SceneSnapshot.from_npz(record.scene_npz)
    facts = plan_facts(record, PlanGraspOut.from_proto(response))
    if note:
        facts["note"] = note
    return viewer_html(title=f"adavlg plan {record.request_id} ({record.hand})",
                       scene_xyz_m=scene.points_m, scene_rgb=scene.colors,
                       scene_instance_ids=scene.instance_ids, target_ids=scene.target_ids,
                       grasps=viewer_grasps(model, list(response.grasps)[:top]),
                       facts=facts)
