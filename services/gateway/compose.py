"""Pure helpers of the cluttered composition: target selection and interface slicing."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from adavlg.codecs import (
    InvalidArgumentError,
    from_ndarray,
    is_set,
    pose_to_matrix,
    to_ndarray,
)
from adavlg.v1 import grasp_pb2, perception_pb2, types_pb2
from services.gateway.history import SceneSnapshot

UNKNOWN_INSTANCE = 0


def pixel_point(view: types_pb2.CameraView, u: int, v: int, field: str) -> np.ndarray:
    """World point under pixel (u, v) of a view, from its own depth."""
    intr = view.intrinsics
    if not (0 <= u < intr.width and 0 <= v < intr.height):
        raise InvalidArgumentError.single(field, f"pixel ({u}, {v}) outside the "
                                                 f"{intr.width}x{intr.height} image")
    depth = from_ndarray(view.depth, f"{field}.depth", dtypes=("float32", "uint16"),
                         shape=(intr.height, intr.width), allow_nonfinite=True)
    z = float(depth[v, u]) / (1000.0 if depth.dtype == np.uint16 else 1.0)
    if not np.isfinite(z) or z <= 0:
        raise InvalidArgumentError.single(field, f"no depth at pixel ({u}, {v})")
    cam = np.array([(u - intr.cx) * z / intr.fx, (v - intr.cy) * z / intr.fy, z])
    T = pose_to_matrix(view.camera_to_world, f"{field}.camera_to_world")
    return T[:3, :3] @ cam + T[:3, 3]


def select_instances(request: grasp_pb2.PlanGraspRequest, scene: perception_pb2.PerceiveResponse,
                     points_m: np.ndarray, instance_ids: np.ndarray) -> list[int]:
    """Instance ids to grasp: the requested one (by id or pixel) or every instance."""
    known = [i.instance_id for i in scene.instances]
    kind = request.target.WhichOneof("target") if request.HasField("target") else None
    if kind == "instance_id":
        if request.target.instance_id not in known:
            raise InvalidArgumentError.single(
                "target.instance_id", f"no instance {request.target.instance_id} in the scene "
                f"(found {known})")
        return [request.target.instance_id]
    if kind == "pixel":
        px = request.target.pixel
        if px.view_index >= len(request.views):
            raise InvalidArgumentError.single("target.pixel.view_index",
                                              f"only {len(request.views)} views")
        p = pixel_point(request.views[px.view_index], px.u, px.v, "target.pixel")
        d = np.linalg.norm(points_m - p, axis=1)
        nearest = int(np.argmin(d))
        inst = int(instance_ids[nearest])
        if d[nearest] > 0.01 or inst == 0:
            raise InvalidArgumentError.single(
                "target.pixel", "the pixel lies on the table or background, not on an object")
        return [inst]
    return known


def slice_interface(scene: perception_pb2.PerceiveResponse, points_m: np.ndarray,
                    normals: np.ndarray, instance_ids: np.ndarray, targets: list[int],
                    ) -> types_pb2.GraspInterface:
    """The grasp interface of the target instances: their points, normals and CGRs."""
    on_target = np.isin(instance_ids, targets)
    iface = types_pb2.GraspInterface()
    iface.object.points_m.CopyFrom(to_ndarray(points_m[on_target], "float32"))
    iface.object.normals.CopyFrom(to_ndarray(normals[on_target], "float32"))
    iface.object.instance_id = targets[0] if len(targets) == 1 else 0
    c = scene.cgrs
    if not is_set(c.widths_m):
        return iface
    cgr_inst = from_ndarray(c.instance_ids, "perception.cgrs.instance_ids", dtypes=("int32",))
    keep = np.isin(cgr_inst, targets)
    for name in ("contact_points_m", "approaches", "baselines", "widths_m",
                 "contact_probabilities", "instance_ids", "point_indices"):
        arr = from_ndarray(getattr(c, name), f"perception.cgrs.{name}")
        getattr(iface.cgrs, name).CopyFrom(to_ndarray(arr[keep]))
    return iface


def instance_objects(points_m: np.ndarray, normals: np.ndarray, instance_ids: np.ndarray,
                     targets: list[int]) -> dict[int, types_pb2.ObjectGeometry]:
    """Each target instance's own points and normals. A grasp is scored against the object
    it was planned on: its neighbours' points would add contacts to its HOI that are
    collisions, not holds, and move the object context the scorer reads."""
    out = {}
    for inst in targets:
        on = instance_ids == inst
        geom = types_pb2.ObjectGeometry(instance_id=int(inst))
        geom.points_m.CopyFrom(to_ndarray(points_m[on], "float32"))
        geom.normals.CopyFrom(to_ndarray(normals[on], "float32"))
        out[int(inst)] = geom
    return out


def group_by_instance(candidate_instances: np.ndarray, known: set[int],
                      ) -> dict[int, np.ndarray]:
    """Candidate indices (request order) per instance with a geometry of its own; candidates
    on an unknown instance (0, or one not in ``known``) under UNKNOWN_INSTANCE."""
    inst = np.where(np.isin(candidate_instances, list(known)), candidate_instances,
                    UNKNOWN_INSTANCE)
    return {int(i): np.flatnonzero(inst == i) for i in np.unique(inst)}


def axis_shifts_m(step_m: float) -> np.ndarray:
    """[6, 3]: +-step_m along world x, y and z (m)."""
    return np.concatenate([np.eye(3), -np.eye(3)]) * step_m


def shifted_grasps(grasps: list[types_pb2.HandGrasp], shifts_m: np.ndarray,
                   ) -> list[types_pb2.HandGrasp]:
    """Copies of every grasp with its base pose (and pre-grasp) moved by each world-frame
    shift in ``shifts_m`` [S, 3] (m): grasp-major, S copies per grasp. Joints, type and
    width are kept, so a scorer judges the same grasp a few mm off, as perception or the
    robot's own pose error would place it."""
    out = []
    for g in grasps:
        for dx, dy, dz in np.asarray(shifts_m, np.float64):
            c = types_pb2.HandGrasp()
            c.CopyFrom(g)
            for pose in (c.base_pose, c.pregrasp_pose):
                pose.position_m.x += dx
                pose.position_m.y += dy
                pose.position_m.z += dz
            out.append(c)
    return out


def _points_or_empty(msg: types_pb2.NdArray, field: str) -> np.ndarray:
    if not is_set(msg):
        return np.zeros((0, 3), np.float32)
    return np.asarray(from_ndarray(msg, field, shape=(None, 3)), np.float32)


def perceived_snapshot(scene: perception_pb2.PerceiveResponse,
                       target_ids: list[int] | tuple[int, ...]) -> SceneSnapshot:
    """The fused cloud a cluttered plan saw (empty when perception found nothing)."""
    points = _points_or_empty(scene.points_m, "perception.points_m")
    n = len(points)
    ids = (np.asarray(from_ndarray(scene.instance_ids, "perception.instance_ids", shape=(n,)),
                      np.int32) if is_set(scene.instance_ids) else np.zeros(n, np.int32))
    colors = (from_ndarray(scene.colors, "perception.colors", dtypes=("uint8",), shape=(n, 3))
              if is_set(scene.colors) else None)
    return SceneSnapshot(points, colors, ids, tuple(int(t) for t in target_ids))


def highlighted_instances(targets: list[int], grasps: Sequence[types_pb2.HandGrasp],
                          ) -> list[int]:
    """What a kept plan's viewer highlights, what the robot would pick: the requested object,
    else the one the best grasp is on (else every instance planned on)."""
    if len(targets) == 1 or not grasps:
        return list(targets)
    return [grasps[0].source.instance_id]


def interface_snapshot(obj: types_pb2.ObjectGeometry,
                       scene_points_m: types_pb2.NdArray) -> SceneSnapshot:
    """An interface plan's object (the target) and the scene points around it."""
    target = obj.instance_id or 1  # 0 means background in a snapshot
    obj_points = _points_or_empty(obj.points_m, "interface.object.points_m")
    scene_points = _points_or_empty(scene_points_m, "scene_points_m")
    ids = np.concatenate([np.full(len(obj_points), target, np.int32),
                          np.zeros(len(scene_points), np.int32)])
    return SceneSnapshot(np.concatenate([obj_points, scene_points]), None, ids, (target,))
