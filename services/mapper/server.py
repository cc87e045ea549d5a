"""MapperService servicer: decode the interface, call ``core.map_grasps``, encode HandGrasps."""

from __future__ import annotations

import asyncio
import time

import grpc
import numpy as np

from adavlg.codecs import (
    InvalidArgumentError,
    from_ndarray,
    is_set,
    matrix_to_quat_xyzw,
    vec3,
    vec3_to_array,
)
from adavlg.v1 import mapper_pb2 as pb
from adavlg.v1 import mapper_pb2_grpc as pb_grpc
from adavlg.v1 import types_pb2
from services.hands.model import HandModel
from services.hands.registry import BUILTIN_DIR, hand_dir, list_hands, load_hand
from services.hands.spec import HandSpecError
from services.mapper.core import (
    CGRs,
    MappedGrasps,
    MapperConstraints,
    MapperInputError,
    MapperOptions,
    map_grasps,
    table_skim_options,
)
from services.runtime.config import env_int, env_str
from services.runtime.errors import FailedPreconditionError, NotFoundError
from services.runtime.interceptors import current_request_id
from services.runtime.limits import check_scene_extent
from services.runtime.logs import get_logger
from services.runtime.server import ServiceDefinition
from services.taxonomy import feix_name

_FLOATS = ("float32", "float64")
_INT32 = np.iinfo(np.int32)
# The table-skimming depth for low objects (core.table_skim_options): off until validation
# clutter says otherwise (docs/results/table_skim_depth.md).
TABLE_SKIM = "off"


def table_skim() -> dict[str, float | bool | None]:
    """The served table-skim setting, ``ADAVLG_MAPPER_TABLE_SKIM`` (off/fallback/all)."""
    mode = env_str("ADAVLG_MAPPER_TABLE_SKIM", TABLE_SKIM)
    try:
        return table_skim_options(mode)
    except ValueError as exc:
        raise ValueError(f"ADAVLG_MAPPER_TABLE_SKIM: {exc}") from exc
_log = get_logger("adavlg.mapper")


def get_hand_model(name: str) -> HandModel:
    """A hand fit to serve: loads and has current lookup tables.

    Unknown -> NotFoundError; anything wrong with a hand's files -> FailedPreconditionError
    naming the hand and the problem (a user hand's files can fail in any way, so every error
    is caught here rather than surfacing as INTERNAL)."""
    if name not in list_hands():
        raise NotFoundError(f"unknown hand '{name}'; known: {', '.join(list_hands())}")
    try:
        model = load_hand(name)
        if model.tables is None:
            raise HandSpecError(
                f"no lookup tables built from its current URDF + spec; run "
                f"`python -m services.hands build {name}`")
    except Exception as exc:
        raise FailedPreconditionError(f"hand '{name}' is broken: {exc}") from exc
    return model


def served_hand(name: str) -> tuple[HandModel, types_pb2.HandInfo]:
    """`get_hand_model` and its HandInfo (which reads the model's tables too)."""
    model = get_hand_model(name)
    try:
        return model, hand_info(model)
    except Exception as exc:
        raise FailedPreconditionError(f"hand '{name}' is broken: {exc}") from exc


def hand_info(model: HandModel) -> types_pb2.HandInfo:
    ranges = model.width_ranges_m
    origin = "builtin" if hand_dir(model.name).parent == BUILTIN_DIR else "user"
    return types_pb2.HandInfo(
        name=model.name, joint_names=model.joint_names,
        actuated_joint_names=model.actuated_joint_names, base_link=model.spec.base_link,
        min_width_m=float(ranges[:, 0].min()), max_width_m=float(ranges[:, 1].max()),
        origin=origin,
        grasp_types=[types_pb2.GraspTypeInfo(
            name=t.name, feix_id=t.feix_id, feix_name=feix_name(t.feix_id),
            min_width_m=t.width_min_m, max_width_m=t.width_max_m,
            contact_links=list(t.contact_links)) for t in model.grasp_types])


def decode_cgrs(msg: types_pb2.ContactGraspArray, field: str) -> CGRs:
    # Non-finite values pass the codec so the core can name the offending row.
    pts = from_ndarray(msg.contact_points_m, f"{field}.contact_points_m", dtypes=_FLOATS,
                       shape=(None, 3), allow_nonfinite=True)
    n = pts.shape[0]
    def arr(name: str, shape: tuple[int | None, ...]) -> np.ndarray:
        return from_ndarray(getattr(msg, name), f"{field}.{name}", dtypes=_FLOATS, shape=shape,
                            allow_nonfinite=True)
    probs = (arr("contact_probabilities", (n,)) if is_set(msg.contact_probabilities)
             else np.ones(n))
    return CGRs(contact_point_m=pts, approach=arr("approaches", (n, 3)),
                baseline=arr("baselines", (n, 3)), width_m=arr("widths_m", (n,)),
                probability=probs)


def check_cloud_extent(points: np.ndarray, field: str) -> None:
    """Refuse a cloud wider than the scene bound along any axis, naming ``field``."""
    if len(points) == 0:
        return
    pts = np.asarray(points, dtype=np.float64)  # float32 max - min can overflow to inf
    check_scene_extent(pts.max(axis=0) - pts.min(axis=0), field,
                       " (crop it to the robot's workspace)")


def decode_instance_ids(msg: types_pb2.NdArray, field: str, n: int) -> np.ndarray:
    ids = from_ndarray(msg, field, dtypes=("int32", "int64"), shape=(n,))
    # Echoed into the int32 ContactGrasp.instance_id of each grasp.
    bad = (ids < _INT32.min) | (ids > _INT32.max)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InvalidArgumentError.single(
            field, f"[{i}] = {int(ids[i])} is outside int32 [{_INT32.min}, {_INT32.max}]")
    return ids


def decode_constraints(request: pb.MapRequest, model: HandModel) -> MapperConstraints:
    c = request.constraints
    wanted = [list(request.interface.grasp_types), list(c.grasp_types)]
    nonempty = [w for w in wanted if w]
    allowed = None
    if nonempty:
        allowed = [t for t in nonempty[0] if all(t in w for w in nonempty[1:])]
        known = set(model.grasp_type_names)
        for path, names in (("interface.grasp_types", wanted[0]),
                            ("constraints.grasp_types", wanted[1])):
            for i, t in enumerate(names):
                if t not in known:
                    raise InvalidArgumentError.single(
                        f"{path}[{i}]", f"hand '{model.name}' has no grasp type '{t}' "
                        f"(has {model.grasp_type_names})")
    for name in ("min_width_m", "max_width_m"):
        value = getattr(c, name)
        if not (np.isfinite(value) and value >= 0):
            raise InvalidArgumentError.single(
                f"constraints.{name}", f"must be finite and >= 0 (0 = no bound), got {value}")
    width = None
    if c.min_width_m > 0 or c.max_width_m > 0:
        # 0 = open on that side (types.proto): the core takes inf as no upper bound.
        hi = c.max_width_m if c.max_width_m > 0 else np.inf
        if hi < c.min_width_m:
            raise InvalidArgumentError.single(
                "constraints.max_width_m",
                f"{c.max_width_m} is below constraints.min_width_m {c.min_width_m}")
        width = (c.min_width_m, hi)
    axis = None
    angle = np.pi / 2
    if not c.HasField("approach_cone_axis") and c.max_approach_angle_deg != 0:
        # "Unset axis = no cone" (types.proto): an angle alone would be silently dropped.
        raise InvalidArgumentError.single(
            "constraints.max_approach_angle_deg",
            "needs approach_cone_axis (e.g. (0, 0, -1) for approaches from above); "
            "unset axis = no cone")
    if c.HasField("approach_cone_axis"):
        axis = vec3_to_array(c.approach_cone_axis)
        # Any finite non-zero scale is fine: the core normalises without overflow.
        if not np.isfinite(axis).all() or not np.abs(axis).max() > 0:
            raise InvalidArgumentError.single("constraints.approach_cone_axis",
                                              "must be a non-zero finite vector")
        if not 0 < c.max_approach_angle_deg <= 180:
            raise InvalidArgumentError.single("constraints.max_approach_angle_deg",
                                              "must lie in (0, 180] when an axis is given")
        angle = np.deg2rad(c.max_approach_angle_deg)
    max_candidates = c.max_candidates or env_int("ADAVLG_MAPPER_MAX_CANDIDATES", 256)
    return MapperConstraints(allowed_grasp_types=allowed, width_range_m=width,
                             approach_cone_axis=axis, approach_cone_max_angle_rad=angle,
                             max_candidates=max_candidates)


def encode_grasps(mapped: MappedGrasps, cgrs: CGRs,
                  instance_ids: np.ndarray) -> list[types_pb2.HandGrasp]:
    """One HandGrasp per candidate; rotations converted in one vectorised call."""
    q_base = matrix_to_quat_xyzw(mapped.T_world_base[:, :3, :3])
    q_pre = matrix_to_quat_xyzw(mapped.T_world_pregrasp[:, :3, :3])
    t_base = mapped.T_world_base[:, :3, 3]
    t_pre = mapped.T_world_pregrasp[:, :3, 3]
    i = mapped.cgr_index
    p, va, vb = cgrs.contact_point_m[i], cgrs.approach[i], cgrs.baseline[i]
    w, prob = np.asarray(cgrs.width_m)[i], np.asarray(cgrs.probability)[i]
    out = []
    for k in range(len(mapped)):  # message construction; the maths above is batched
        out.append(types_pb2.HandGrasp(
            hand=mapped.hand, grasp_type=mapped.grasp_type_names[mapped.grasp_type_index[k]],
            base_pose=types_pb2.Pose(position_m=vec3(t_base[k]), orientation=types_pb2.Quaternion(
                x=q_base[k, 0], y=q_base[k, 1], z=q_base[k, 2], w=q_base[k, 3])),
            pregrasp_pose=types_pb2.Pose(position_m=vec3(t_pre[k]),
                                         orientation=types_pb2.Quaternion(
                x=q_pre[k, 0], y=q_pre[k, 1], z=q_pre[k, 2], w=q_pre[k, 3])),
            joint_names=mapped.joint_names, joint_positions=mapped.q_full[k].tolist(),
            preshape_joint_positions=mapped.q_preshape[k].tolist(),
            depth_offset_m=float(mapped.depth_m[k]), score=float(mapped.score[k]),
            width_m=float(w[k]),
            source=types_pb2.ContactGrasp(
                contact_point_m=vec3(p[k]), approach=vec3(va[k]), baseline=vec3(vb[k]),
                width_m=float(w[k]), contact_probability=float(prob[k]),
                instance_id=int(instance_ids[i[k]]), point_index=int(i[k]))))
    return out


def wire_field(core_field: str, scene_field: str) -> str:
    """The request path of a core input name (``cgrs[3].approach`` lives in the interface;
    the clouds, the table, the depths and the constraints have their own wire fields)."""
    head, sep, rest = core_field.partition("[")
    wire = {"scene_cloud_m": scene_field, "object_cloud_m": "interface.object.points_m",
            "table": "table_z_m", "options.depths_m": "depths_m",
            "constraints.width_range_m": "constraints.min_width_m",
            "constraints.allowed_grasp_types": "constraints.grasp_types"}
    if head in wire:
        return wire[head] + sep + rest
    if head.startswith("constraints."):
        return core_field
    return f"interface.{core_field}"


def run_map(request: pb.MapRequest) -> pb.MapResponse:
    """Decode -> core -> encode; runs in a worker thread."""
    started = time.perf_counter()
    if not request.hand:
        raise InvalidArgumentError.single("hand", "required")
    model = get_hand_model(request.hand)
    obj = request.interface.object
    object_points = from_ndarray(obj.points_m, "interface.object.points_m", dtypes=_FLOATS,
                                 shape=(None, 3))
    check_cloud_extent(object_points, "interface.object.points_m")
    cgrs = decode_cgrs(request.interface.cgrs, "interface.cgrs")
    n = len(cgrs)
    instance_ids = (decode_instance_ids(request.interface.cgrs.instance_ids,
                                        "interface.cgrs.instance_ids", n)
                    if is_set(request.interface.cgrs.instance_ids)
                    else np.full(n, obj.instance_id))
    scene_field = "interface.object.points_m"  # absent scene = the object points
    scene = object_points
    if is_set(request.scene_points_m):
        scene_field = "scene_points_m"
        scene = from_ndarray(request.scene_points_m, scene_field, dtypes=_FLOATS,
                             shape=(None, 3))
        check_cloud_extent(scene, scene_field)
    table = request.table_z_m if request.HasField("table_z_m") else None
    if table is not None and not np.isfinite(table):
        raise InvalidArgumentError.single("table_z_m", "must be finite")
    options = MapperOptions(**table_skim())
    if request.depths_m:
        depths = np.asarray(request.depths_m)
        if not np.isfinite(depths).all() or (depths < -0.05).any() or (depths > 0.2).any():
            raise InvalidArgumentError.single("depths_m", "each depth must lie in [-0.05, 0.2] m")
        options.depths_m = depths
    constraints = decode_constraints(request, model)
    decoded = time.perf_counter()
    try:
        mapped = map_grasps(cgrs, model, scene_cloud_m=scene, table=table,
                            constraints=constraints, options=options,
                            object_cloud_m=object_points)
    except MapperInputError as exc:
        raise InvalidArgumentError.single(wire_field(exc.field, scene_field), exc.message) from exc
    mapped_at = time.perf_counter()
    grasps = encode_grasps(mapped, cgrs, instance_ids)
    response = pb.MapResponse(
        request_id=current_request_id(), grasps=grasps,
        ranking=types_pb2.RANKING_CGR_PROBABILITY,
        stats=pb.MapStats(generated=mapped.generated,
                          rejected_constraints=mapped.rejected_constraints,
                          rejected_collision=mapped.rejected_collision, returned=len(grasps)))
    done = time.perf_counter()
    response.timings.stage_ms.update({"decode": (decoded - started) * 1000,
                                      "map": (mapped_at - decoded) * 1000,
                                      "encode": (done - mapped_at) * 1000})
    response.timings.total_ms = (done - started) * 1000
    return response


class MapperServicer(pb_grpc.MapperServiceServicer):
    async def Map(self, request: pb.MapRequest,
                  context: grpc.aio.ServicerContext) -> pb.MapResponse:
        # CPU-bound numpy work off the event loop so health checks stay responsive;
        # to_thread copies the context, so the request id follows into the worker.
        return await asyncio.to_thread(run_map, request)

    async def ListHands(self, request: pb.ListHandsRequest,
                        context: grpc.aio.ServicerContext) -> pb.ListHandsResponse:
        hands = []
        for name in list_hands():  # re-scanned so hands added at run time appear
            try:
                _, info = await asyncio.to_thread(served_hand, name)
            except (FailedPreconditionError, NotFoundError) as exc:
                # One broken user hand must not hide the others; NOT_FOUND = removed meanwhile.
                _log.warning("hand skipped", hand=name, error=str(exc))
                continue
            hands.append(info)
        return pb.ListHandsResponse(hands=hands)

    async def GetHand(self, request: pb.GetHandRequest,
                      context: grpc.aio.ServicerContext) -> pb.GetHandResponse:
        model, info = await asyncio.to_thread(served_hand, request.name)
        return pb.GetHandResponse(hand=info, urdf=model.urdf_text,
                                  spec_yaml=model.spec_text)


async def _preload() -> None:
    """Load every hand and its tables (and warm the sphere tables) before SERVING."""
    def load_all() -> None:
        for name in list_hands():
            # A broken user hand must not take the service down with it; it is reported and
            # answered as NOT_FOUND/INVALID until fixed.
            try:
                model = load_hand(name)
                model.lookup_spheres(np.zeros(1, np.int64), model.width_ranges_m[:1, 0])
            except Exception as exc:
                _log.exception("hand failed to load", hand=name, error=str(exc))
    table_skim()  # a bad setting stops the service at start, naming the variable
    await asyncio.to_thread(load_all)


def definition() -> ServiceDefinition:
    return ServiceDefinition("mapper", MapperServicer(),
                             pb_grpc.add_MapperServiceServicer_to_server, load=_preload)
