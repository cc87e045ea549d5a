"""PerceptionService servicer: decode views, run ``core.perceive``, encode, cache the scene."""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import grpc
import numpy as np

from adavlg.codecs import FieldViolation, InvalidArgumentError, to_ndarray, vec3
from adavlg.v1 import perception_pb2 as pb
from adavlg.v1 import perception_pb2_grpc as pb_grpc
from adavlg.v1.types_pb2 import ContactGraspArray
from services.perception.cache import SceneCache
from services.perception.cgr import CgrOptions, SceneCgrs, merge_cgrs, sample_instance_cgrs
from services.perception.core import PerceptionOptions, Scene, perceive
from services.perception.features import Backbone, make_backbone
from services.perception.fusion import DEFAULT_WORKSPACE_M
from services.perception.grounding import (
    CATEGORIES,
    SERVED_WEIGHTS,
    GroundingNet,
    InstanceReading,
    ground,
    load_model,
    read_instances,
)
from services.perception.instances import DEFAULT_SEGMENTATION, check_segmentation
from services.perception.views import decode_views, decode_workspace
from services.runtime.config import env_float, env_int, env_str
from services.runtime.errors import NotFoundError, UnimplementedError
from services.runtime.interceptors import current_request_id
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
        # Refused here, before fusing: the mapper could not take the scene cloud anyway.
        opts.workspace = decode_workspace(request.workspace, "workspace")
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


# An instance is labelled with the grounding model's category when it is at least this sure;
# other categories at least ALTERNATIVE_MIN_PROBABILITY likely are its alternative labels.
LABEL_MIN_PROBABILITY = 0.5
ALTERNATIVE_MIN_PROBABILITY = 0.05


@dataclass
class CachedScene:
    scene: Scene
    readings: list[InstanceReading]  # empty without a grounding model
    cgr_options: CgrOptions  # as the scene was perceived with (Ground resamples with them)


def instance_labels(readings: list[InstanceReading]) -> dict[int, tuple[str, list[str]]]:
    """Per instance: its label ("" when the model is unsure or calls it 'other') and the other
    plausible categories, most probable first ('other' is never one)."""
    out = {}
    for r in readings:
        p = np.asarray(r.category_probabilities)
        order = np.argsort(-p, kind="stable")
        k = int(order[0])
        label = CATEGORIES[k] if CATEGORIES[k] != "other" and p[k] >= LABEL_MIN_PROBABILITY \
            else ""
        alternatives = [CATEGORIES[j] for j in order if p[j] >= ALTERNATIVE_MIN_PROBABILITY
                        and CATEGORIES[j] not in ("other", label)]
        out[r.instance_id] = (label, alternatives)
    return out


def encode_cgrs(cgrs: SceneCgrs, out: ContactGraspArray) -> None:
    out.contact_points_m.CopyFrom(to_ndarray(cgrs.contact_points_m, "float32"))
    out.approaches.CopyFrom(to_ndarray(cgrs.approaches, "float32"))
    out.baselines.CopyFrom(to_ndarray(cgrs.baselines, "float32"))
    out.widths_m.CopyFrom(to_ndarray(cgrs.widths_m, "float32"))
    out.contact_probabilities.CopyFrom(to_ndarray(cgrs.probabilities, "float32"))
    out.instance_ids.CopyFrom(to_ndarray(cgrs.instance_ids, "int32"))
    out.point_indices.CopyFrom(to_ndarray(cgrs.point_indices, "int64"))


def encode_scene(scene: Scene, scene_id: str,
                 labels: dict[int, tuple[str, list[str]]] | None = None) -> pb.PerceiveResponse:
    labels = labels or {}
    c = scene.cloud
    resp = pb.PerceiveResponse(
        request_id=current_request_id(), scene_id=scene_id,
        points_m=to_ndarray(c.points_m, "float32"), normals=to_ndarray(c.normals, "float32"),
        colors=to_ndarray(c.colors, "uint8"),
        descriptors=to_ndarray(scene.descriptors, "float32"),
        instance_ids=to_ndarray(scene.instance_ids, "int32"), table_z_m=scene.table_z_m,
        instances=[pb.SceneInstance(instance_id=i.instance_id, point_count=i.point_count,
                                    centroid_m=vec3(i.centroid_m), extent_m=vec3(i.extent_m),
                                    label=labels.get(i.instance_id, ("", []))[0],
                                    alternative_labels=labels.get(i.instance_id, ("", []))[1])
                   for i in scene.instances])
    encode_cgrs(scene.cgrs, resp.cgrs)
    resp.timings.stage_ms.update(scene.stage_ms)
    resp.timings.total_ms = sum(scene.stage_ms.values())
    resp.empty_reason = scene.empty_reason
    return resp


class PerceptionServicer(pb_grpc.PerceptionServiceServicer):
    def __init__(self) -> None:
        self.backbone: Backbone | None = None
        self.grounding: GroundingNet | None = None
        self.embedder = None
        path = env_str("ADAVLG_PERCEPTION_GROUNDING_WEIGHTS", str(SERVED_WEIGHTS))
        self.grounding_weights = None if path.lower() in ("", "none") else Path(path)
        self.cache: SceneCache[CachedScene] = SceneCache(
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
        if self.grounding_weights is not None:
            if not self.grounding_weights.is_file():
                raise FileNotFoundError(
                    f"ADAVLG_PERCEPTION_GROUNDING_WEIGHTS={self.grounding_weights} does not "
                    "exist (none = serve without grounding)")
            from services.embedding import default_embedder

            self.grounding = await asyncio.to_thread(load_model, self.grounding_weights)
            self.embedder = await asyncio.to_thread(default_embedder)

    def _run(self, request: pb.PerceiveRequest,
             should_stop: Callable[[], bool] | None = None) -> pb.PerceiveResponse:
        views = decode_views(list(request.views))
        if all(not np.isfinite(v.depth_m).any() for v in views):
            raise InvalidArgumentError([FieldViolation(f"views[{i}].depth", "no valid depth "
                                                       "pixel (all zero, NaN or inf)")
                                        for i in range(len(views))])
        opts = decode_options(request)
        scene = perceive(views, self.backbone, opts, should_stop)
        readings: list[InstanceReading] = []
        if self.grounding is not None and not scene.empty_reason:
            t0 = time.perf_counter()
            c = scene.cloud
            readings = read_instances(self.grounding, c.points_m.astype(np.float64),
                                      c.normals.astype(np.float64), c.colors,
                                      scene.instance_ids, scene.table_z_m)
            scene.stage_ms["categories"] = (time.perf_counter() - t0) * 1000
        scene_id = ("" if scene.empty_reason else
                    self.cache.put(CachedScene(scene, readings, opts.cgr)))
        return encode_scene(scene, scene_id, instance_labels(readings))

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

    def _ground(self, request: pb.GroundRequest) -> pb.GroundResponse:
        t0 = time.perf_counter()
        if self.grounding is None or self.embedder is None:
            raise UnimplementedError(
                "Ground is not available: this perception service was started with "
                "ADAVLG_PERCEPTION_GROUNDING_WEIGHTS=none (unset it for the committed model)")
        if not request.scene_id:
            raise InvalidArgumentError.single("scene_id", "required (from a Perceive response)")
        cached = self.cache.get(request.scene_id)
        if cached is None:
            raise NotFoundError(f"scene '{request.scene_id}' is not cached (expired after "
                                f"{self.cache.ttl_s:g} s or evicted); perceive again")
        which = request.target.WhichOneof("target") if request.HasField("target") else None
        if which == "pixel":
            raise InvalidArgumentError.single(
                "target.pixel", "Ground takes an instance id; pixels are resolved by the "
                "gateway (PlanGrasp with target.pixel)")
        instance = request.target.instance_id if which == "instance_id" else 0
        if not instance and not request.object_phrase.strip():
            raise InvalidArgumentError.single("object_phrase",
                                              "required unless target.instance_id is set")
        for name in ("object_phrase", "part_phrase"):
            if len(getattr(request, name)) > 500:
                raise InvalidArgumentError.single(name, "longer than 500 characters")
        scene = cached.scene
        c, g = scene.cloud, scene.cgrs

        def own_cgrs(instance_id: int) -> SceneCgrs:
            return sample_instance_cgrs(c.points_m, c.normals, scene.instance_ids, instance_id,
                                        scene.table_normal, scene.table_z_m,
                                        cached.cgr_options)

        try:
            result = ground(cached.readings, scene.instance_ids, g.instance_ids,
                            g.point_indices, request.object_phrase, request.part_phrase,
                            self.embedder.encode, instance, c.points_m, own_cgrs)
        except LookupError as exc:
            if instance:
                raise InvalidArgumentError.single("target.instance_id", str(exc)) from exc
            raise NotFoundError(str(exc)) from exc
        rows = result.rows
        on_part = (result.cgrs if result.cgrs is not None else g).take(result.cgr_rows)
        functional = merge_cgrs([on_part, result.part_cgrs], len(on_part) + len(result.part_cgrs))
        resp = pb.GroundResponse(request_id=current_request_id(),
                                 instance_id=result.instance_id, confidence=result.confidence,
                                 part_probabilities=to_ndarray(result.part_probabilities,
                                                               "float32"))
        obj = resp.interface.object
        obj.points_m.CopyFrom(to_ndarray(c.points_m[rows], "float32"))
        obj.normals.CopyFrom(to_ndarray(c.normals[rows], "float32"))
        obj.instance_id = result.instance_id
        obj.label = result.category if result.category != "other" else ""
        if scene.descriptors.shape[1]:
            obj.descriptors.CopyFrom(to_ndarray(scene.descriptors[rows], "float32"))
        encode_cgrs(functional, resp.interface.cgrs)
        if result.cgrs is not None:
            encode_cgrs(result.cgrs, resp.object_cgrs)
        resp.part = result.part
        resp.note = result.note
        resp.timings.stage_ms["ground"] = (time.perf_counter() - t0) * 1000
        return resp

    async def Ground(self, request: pb.GroundRequest,
                     context: grpc.aio.ServicerContext) -> pb.GroundResponse:
        return await asyncio.to_thread(self._ground, request)


def definition() -> ServiceDefinition:
    servicer = PerceptionServicer()
    return ServiceDefinition("perception", servicer,
                             pb_grpc.add_PerceptionServiceServicer_to_server, load=servicer.load)
