"""PerceptionService servicer: decode views, run ``core.perceive``, encode, cache the scene."""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable

import grpc
import numpy as np

from adavlg.codecs import FieldViolation, InvalidArgumentError, to_ndarray, vec3, vec3_to_array
from adavlg.v1 import perception_pb2 as pb
from adavlg.v1 import perception_pb2_grpc as pb_grpc
from services.perception.cache import SceneCache
from services.perception.cgr import CgrOptions
from services.perception.core import PerceptionOptions, Scene, perceive
from services.perception.features import Backbone, make_backbone
from services.perception.fusion import DEFAULT_WORKSPACE_M
from services.perception.instances import DEFAULT_SEGMENTATION, check_segmentation
from services.perception.views import decode_views
from services.runtime.config import env_float, env_int, env_str
from services.runtime.errors import UnimplementedError
from services.runtime.interceptors import current_request_id
from services.runtime.limits import check_scene_extent
from services.runtime.server import ServiceDefinition


def segmentation() -> str:
    """The served instance segmentation, ``ADAVLG_PERCEPTION_SEGMENTATION`` (euclidean/crease;
    default `instances.DEFAULT_SEGMENTATION`, docs/results/segmentation.md)."""
    method = env_str("ADAVLG_PERCEPTION_SEGMENTATION", DEFAULT_SEGMENTATION)
    try:
        check_segmentation(method)
    except ValueError as exc:
        raise ValueError(f"ADAVLG_PERCEPTION_SEGMENTATION: {exc}") from exc
    return method


def decode_options(request: pb.PerceiveRequest) -> PerceptionOptions:
    o = request.options
    opts = PerceptionOptions(segmentation=segmentation())
    if request.HasField("workspace"):
        lo, hi = vec3_to_array(request.workspace.min_m), vec3_to_array(request.workspace.max_m)
        if not (np.isfinite(lo).all() and np.isfinite(hi).all() and (hi > lo).all()):
            raise InvalidArgumentError.single("workspace", "need finite min_m < max_m per axis")
        # Refused here, before fusing: the mapper could not take the scene cloud anyway.
        check_scene_extent(hi - lo, "workspace")
        opts.workspace = (lo, hi)
    else:
        opts.workspace = DEFAULT_WORKSPACE_M
    if o.voxel_size_m:
        if not 0.0005 <= o.voxel_size_m <= 0.05:
            raise InvalidArgumentError.single("options.voxel_size_m", "must lie in [0.5, 50] mm")
        opts.voxel_size_m = o.voxel_size_m
    cgr = CgrOptions()
    if o.max_cgrs:
        cgr.max_cgrs = int(o.max_cgrs)
    if o.friction_coefficient:
        if not 0 < o.friction_coefficient <= 5:
            raise InvalidArgumentError.single("options.friction_coefficient", "must lie in (0, 5]")
        cgr.friction_coefficient = o.friction_coefficient
    if o.min_width_m or o.max_width_m:
        lo_w = o.min_width_m or cgr.min_width_m
        hi_w = o.max_width_m or cgr.max_width_m
        if not 0 < lo_w < hi_w <= 0.5:
            raise InvalidArgumentError.single("options.max_width_m",
                                              "need 0 < min_width_m < max_width_m <= 0.5")
        cgr.min_width_m, cgr.max_width_m = lo_w, hi_w
    opts.cgr = cgr
    opts.compute_descriptors = not o.skip_descriptors
    return opts


def encode_scene(scene: Scene, scene_id: str) -> pb.PerceiveResponse:
    c = scene.cloud
    resp = pb.PerceiveResponse(
        request_id=current_request_id(), scene_id=scene_id,
        points_m=to_ndarray(c.points_m, "float32"), normals=to_ndarray(c.normals, "float32"),
        colors=to_ndarray(c.colors, "uint8"),
        descriptors=to_ndarray(scene.descriptors, "float32"),
        instance_ids=to_ndarray(scene.instance_ids, "int32"), table_z_m=scene.table_z_m,
        instances=[pb.SceneInstance(instance_id=i.instance_id, point_count=i.point_count,
                                    centroid_m=vec3(i.centroid_m), extent_m=vec3(i.extent_m))
                   for i in scene.instances])
    g = scene.cgrs
    resp.cgrs.contact_points_m.CopyFrom(to_ndarray(g.contact_points_m, "float32"))
    resp.cgrs.approaches.CopyFrom(to_ndarray(g.approaches, "float32"))
    resp.cgrs.baselines.CopyFrom(to_ndarray(g.baselines, "float32"))
    resp.cgrs.widths_m.CopyFrom(to_ndarray(g.widths_m, "float32"))
    resp.cgrs.contact_probabilities.CopyFrom(to_ndarray(g.probabilities, "float32"))
    resp.cgrs.instance_ids.CopyFrom(to_ndarray(g.instance_ids, "int32"))
    resp.cgrs.point_indices.CopyFrom(to_ndarray(g.point_indices, "int64"))
    resp.timings.stage_ms.update(scene.stage_ms)
    resp.timings.total_ms = sum(scene.stage_ms.values())
    resp.empty_reason = scene.empty_reason
    return resp


class PerceptionServicer(pb_grpc.PerceptionServiceServicer):
    def __init__(self) -> None:
        self.backbone: Backbone | None = None
        self.cache: SceneCache[Scene] = SceneCache(
            env_int("ADAVLG_PERCEPTION_CACHE_SCENES", 16),
            env_float("ADAVLG_PERCEPTION_CACHE_TTL_S", 600.0))
        # One perception at a time: two cores, and the backbone is not reentrant-fast.
        self._lock = asyncio.Lock()

    async def load(self) -> None:
        import torch

        segmentation()  # a bad setting stops the service at start, naming the variable

        torch.set_num_threads(env_int("ADAVLG_TORCH_THREADS", 1))
        self.backbone = await asyncio.to_thread(make_backbone)
        # Warm-up so the first request does not pay for lazy initialisation.
        await asyncio.to_thread(self.backbone, np.zeros((1, 240, 320, 3), np.uint8))

    def _run(self, request: pb.PerceiveRequest,
             should_stop: Callable[[], bool] | None = None) -> pb.PerceiveResponse:
        views = decode_views(list(request.views))
        if all(not np.isfinite(v.depth_m).any() for v in views):
            raise InvalidArgumentError([FieldViolation(f"views[{i}].depth", "no valid depth "
                                                       "pixel (all zero, NaN or inf)")
                                        for i in range(len(views))])
        opts = decode_options(request)
        scene = perceive(views, self.backbone, opts, should_stop)
        scene_id = self.cache.put(scene) if not scene.empty_reason else ""
        return encode_scene(scene, scene_id)

    async def Perceive(self, request: pb.PerceiveRequest,
                       context: grpc.aio.ServicerContext) -> pb.PerceiveResponse:
        stop = threading.Event()
        async with self._lock:
            work = asyncio.ensure_future(asyncio.to_thread(self._run, request, stop.is_set))
            try:
                return await asyncio.shield(work)
            except asyncio.CancelledError:
                # The client gave up (deadline, cancel): stop the worker at its next stage and
                # keep the lock until it has, so orphaned work never runs beside the next
                # request.
                stop.set()
                await asyncio.gather(work, return_exceptions=True)
                raise

    async def Ground(self, request: pb.GroundRequest,
                     context: grpc.aio.ServicerContext) -> pb.GroundResponse:
        raise UnimplementedError(
            "Ground (object/part grounding from language) is not available in this release; it "
            "lands with the cognitive prior.")


def definition() -> ServiceDefinition:
    servicer = PerceptionServicer()
    return ServiceDefinition("perception", servicer,
                             pb_grpc.add_PerceptionServiceServicer_to_server, load=servicer.load)
