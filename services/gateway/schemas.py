"""HTTP (JSON) schema of the gateway and its translation to and from the v1 protobuf contract.

Arrays travel either as nested lists (handy for curl) or as packed base64
``{"dtype": "float32", "shape": [N, 3], "data_b64": "..."}`` (compact; same bytes as NdArray).
"""

from __future__ import annotations

import base64
import binascii
from datetime import UTC, datetime
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from adavlg.codecs import InvalidArgumentError, plan_path, pose_to_matrix, to_ndarray, vec3
from adavlg.v1 import grasp_pb2, mapper_pb2, reasoner_pb2, types_pb2
from services.gateway.history import PlanSummary

Vector3 = Annotated[list[float], Field(min_length=3, max_length=3)]
# The proto's integer widths: a JSON integer beyond them is a 422 naming the field, not an
# overflow while encoding.
Int32 = Annotated[int, Field(ge=-(2 ** 31), le=2 ** 31 - 1)]
UInt32 = Annotated[int, Field(ge=0, le=2 ** 32 - 1)]
PositiveUInt32 = Annotated[int, Field(gt=0, le=2 ** 32 - 1)]
_RANKING = {types_pb2.RANKING_UNSPECIFIED: "unspecified",
            types_pb2.RANKING_CGR_PROBABILITY: "cgr_probability",
            types_pb2.RANKING_SCORER: "scorer",
            types_pb2.RANKING_CGR_TYPE_PRIOR: "cgr_type_prior",
            types_pb2.RANKING_SCORER_TYPE_PRIOR: "scorer_type_prior"}
_MODES = {"interface": grasp_pb2.GRASP_MODE_INTERFACE, "cluttered": grasp_pb2.GRASP_MODE_CLUTTERED,
          "functional": grasp_pb2.GRASP_MODE_FUNCTIONAL}
_MODE_NAMES = {v: k for k, v in _MODES.items()}


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class PackedArray(Strict):
    """A packed little-endian array, byte-identical to the protobuf NdArray."""

    dtype: Literal["float32", "float64", "uint8", "uint16", "int32", "int64", "bool"]
    shape: list[Annotated[int, Field(ge=0, le=2 ** 63 - 1)]]
    data_b64: str


ArrayIn = PackedArray | list[float] | list[list[float]]


def array_to_proto(value: ArrayIn | None, field: str, dtype: str = "float32") -> types_pb2.NdArray:
    """JSON array (nested lists or packed) -> NdArray; byte-length checks happen downstream."""
    if value is None:
        return types_pb2.NdArray()
    if isinstance(value, PackedArray):
        try:
            data = base64.b64decode(value.data_b64, validate=True)
        except (binascii.Error, ValueError) as exc:
            raise InvalidArgumentError.single(f"{field}.data_b64", f"not base64: {exc}") from exc
        enum = types_pb2.DataType.Value(f"DATA_TYPE_{value.dtype.upper()}")
        return types_pb2.NdArray(data=data, dtype=enum, shape=value.shape)
    try:
        arr = np.asarray(value, dtype=np.float64)
    except ValueError as exc:  # numpy refuses ragged nesting outright
        raise InvalidArgumentError.single(
            field, "ragged nested list: every row needs the same length") from exc
    if dtype == "float32" and np.isfinite(arr).all() and (np.abs(arr) > np.finfo(np.float32).max
                                                          ).any():
        raise InvalidArgumentError.single(field, "a value is beyond float32's range (3.4e38)")
    return to_ndarray(arr.astype(dtype))


class Pose(Strict):
    position_m: Vector3
    # Unit quaternion, scalar last.
    orientation_xyzw: Annotated[list[float], Field(min_length=4, max_length=4)]

    @classmethod
    def from_proto(cls, pose: types_pb2.Pose) -> Pose:
        p, o = pose.position_m, pose.orientation
        return cls(position_m=[p.x, p.y, p.z], orientation_xyzw=[o.x, o.y, o.z, o.w])


class ContactGraspIn(Strict):
    contact_point_m: Vector3
    approach: Vector3
    baseline: Vector3
    width_m: float
    contact_probability: float = 1.0
    instance_id: Int32 = 0


class ObjectGeometryIn(Strict):
    points_m: ArrayIn = Field(description="[N, 3] metres, world frame")
    normals: ArrayIn | None = Field(None, description="[N, 3] unit outward normals, world frame")
    instance_id: Int32 = 0
    label: str = ""


class GraspInterfaceIn(Strict):
    object: ObjectGeometryIn
    cgrs: list[ContactGraspIn] = Field(description="contact grasp representations, world frame")
    grasp_types: list[str] = []


class ConstraintsIn(Strict):
    grasp_types: list[str] = []
    min_width_m: float = 0.0
    max_width_m: float = 0.0
    approach_cone_axis: Vector3 | None = Field(
        None, description="unit axis; e.g. [0, 0, -1] with 90 deg = never from below")
    max_approach_angle_deg: float = 0.0
    max_candidates: UInt32 = 0


class IntrinsicsIn(Strict):
    fx: float
    fy: float
    cx: float
    cy: float
    width: PositiveUInt32
    height: PositiveUInt32


class CameraViewIn(Strict):
    """One calibrated RGB-D view. Colour as PNG/JPEG (base64) or a packed uint8 [H, W, 3]
    array; depth as float32 [H, W] metres or uint16 [H, W] millimetres (0/NaN = missing)."""

    camera_id: str = ""
    color_b64: str | None = Field(None, description="PNG or JPEG file, base64")
    rgb: PackedArray | None = None
    depth: PackedArray | None = Field(
        None, description="required, unless sent as a multipart file depth_{i}")
    intrinsics: IntrinsicsIn
    camera_to_world: Pose = Field(description="T_world_camera, OpenCV axes")
    instance_mask: PackedArray | None = Field(None, description="uint16 [H, W], 0 = background")

    def to_proto(self, field: str) -> types_pb2.CameraView:
        v = types_pb2.CameraView(camera_id=self.camera_id)
        if self.color_b64 is not None and self.rgb is not None:  # one colour per view
            raise InvalidArgumentError.single(f"{field}.rgb", "give color_b64 or rgb, not both")
        if self.color_b64 is not None:
            try:
                v.color.encoded = base64.b64decode(self.color_b64, validate=True)
            except (binascii.Error, ValueError) as exc:
                raise InvalidArgumentError.single(f"{field}.color_b64", "not base64") from exc
        elif self.rgb is not None:
            v.color.rgb.CopyFrom(array_to_proto(self.rgb, f"{field}.rgb"))
        if self.depth is not None:
            v.depth.CopyFrom(array_to_proto(self.depth, f"{field}.depth"))
        i = self.intrinsics
        v.intrinsics.CopyFrom(types_pb2.Intrinsics(fx=i.fx, fy=i.fy, cx=i.cx, cy=i.cy,
                                                   width=i.width, height=i.height))
        v.camera_to_world.CopyFrom(types_pb2.Pose(
            position_m=vec3(self.camera_to_world.position_m),
            orientation=types_pb2.Quaternion(**dict(zip("xyzw",
                                                        self.camera_to_world.orientation_xyzw,
                                                        strict=True)))))
        if self.instance_mask is not None:
            v.instance_mask.CopyFrom(array_to_proto(self.instance_mask, f"{field}.instance_mask"))
        return v


class PixelIn(Strict):
    view_index: UInt32
    u: UInt32
    v: UInt32


class TargetIn(Strict):
    """Which object to grasp in a cluttered scene: an instance id or a pixel in a view."""

    instance_id: Int32 | None = None
    pixel: PixelIn | None = None


class WorkspaceIn(Strict):
    min_m: Vector3
    max_m: Vector3


class PlanGraspIn(Strict):
    hand: str
    mode: Literal["interface", "cluttered", "functional"] = "interface"
    interface: GraspInterfaceIn | None = None
    views: list[CameraViewIn] = []
    target: TargetIn | None = None
    workspace: WorkspaceIn | None = None
    scene_points_m: ArrayIn | None = Field(None, description="[M, 3] metres, world frame")
    table_z_m: float | None = Field(None, description="table top height, world z, metres")
    constraints: ConstraintsIn = ConstraintsIn()
    instruction: str = ""

    def to_proto(self) -> grasp_pb2.PlanGraspRequest:
        req = grasp_pb2.PlanGraspRequest(hand=self.hand, mode=_MODES[self.mode],
                                         instruction=self.instruction)
        if self.interface is not None:
            req.interface.CopyFrom(interface_to_proto(self.interface))
        elif self.mode == "interface":
            raise InvalidArgumentError.single("interface", "required in mode 'interface'")
        for i, view in enumerate(self.views):
            req.views.append(view.to_proto(f"views[{i}]"))
        if self.target is not None:
            if self.target.pixel is not None and self.target.instance_id is not None:
                # The proto's oneof would keep only one of them.
                raise InvalidArgumentError.single(
                    "target", "give instance_id or pixel, not both")
            if self.target.pixel is not None:
                px = self.target.pixel
                req.target.pixel.CopyFrom(types_pb2.PixelTarget(view_index=px.view_index, u=px.u,
                                                                v=px.v))
            elif self.target.instance_id is not None:
                req.target.instance_id = self.target.instance_id
        if self.workspace is not None:
            req.workspace.min_m.CopyFrom(vec3(self.workspace.min_m))
            req.workspace.max_m.CopyFrom(vec3(self.workspace.max_m))
        req.scene_points_m.CopyFrom(array_to_proto(self.scene_points_m, "scene_points_m"))
        if self.table_z_m is not None:
            req.table_z_m = self.table_z_m
        req.constraints.CopyFrom(constraints_to_proto(self.constraints))
        return req


def interface_to_proto(iface: GraspInterfaceIn) -> types_pb2.GraspInterface:
    out = types_pb2.GraspInterface(grasp_types=iface.grasp_types)
    out.object.points_m.CopyFrom(array_to_proto(iface.object.points_m, "interface.object.points_m"))
    out.object.normals.CopyFrom(array_to_proto(iface.object.normals, "interface.object.normals"))
    out.object.instance_id = iface.object.instance_id
    out.object.label = iface.object.label
    n = len(iface.cgrs)
    cgr = out.cgrs
    cgr.contact_points_m.CopyFrom(to_ndarray(
        np.array([c.contact_point_m for c in iface.cgrs], np.float32).reshape(n, 3)))
    cgr.approaches.CopyFrom(to_ndarray(
        np.array([c.approach for c in iface.cgrs], np.float32).reshape(n, 3)))
    cgr.baselines.CopyFrom(to_ndarray(
        np.array([c.baseline for c in iface.cgrs], np.float32).reshape(n, 3)))
    cgr.widths_m.CopyFrom(to_ndarray(np.array([c.width_m for c in iface.cgrs], np.float32)))
    cgr.contact_probabilities.CopyFrom(to_ndarray(
        np.array([c.contact_probability for c in iface.cgrs], np.float32)))
    cgr.instance_ids.CopyFrom(to_ndarray(np.array([c.instance_id for c in iface.cgrs], np.int32)))
    return out


def constraints_to_proto(c: ConstraintsIn) -> types_pb2.GraspConstraints:
    out = types_pb2.GraspConstraints(
        grasp_types=c.grasp_types, min_width_m=c.min_width_m, max_width_m=c.max_width_m,
        max_approach_angle_deg=c.max_approach_angle_deg, max_candidates=c.max_candidates)
    if c.approach_cone_axis is not None:
        out.approach_cone_axis.CopyFrom(vec3(c.approach_cone_axis))
    return out


class ContactGraspOut(BaseModel):
    contact_point_m: list[float]
    approach: list[float]
    baseline: list[float]
    width_m: float
    contact_probability: float
    instance_id: int
    point_index: int


class HandGraspOut(BaseModel):
    hand: str
    grasp_type: str
    base_pose: Pose = Field(description="T_world_base")
    T_world_base: list[list[float]] = Field(description="4x4 homogeneous, row-major")
    pregrasp_pose: Pose
    joint_names: list[str]
    joint_positions: list[float] = Field(description="rad (revolute) or m (prismatic)")
    preshape_joint_positions: list[float]
    width_m: float
    depth_offset_m: float
    score: float
    contact_count: int
    source: ContactGraspOut

    @classmethod
    def from_proto(cls, g: types_pb2.HandGrasp) -> HandGraspOut:
        s = g.source
        return cls(
            hand=g.hand, grasp_type=g.grasp_type, base_pose=Pose.from_proto(g.base_pose),
            T_world_base=pose_to_matrix(g.base_pose, "base_pose").tolist(),
            pregrasp_pose=Pose.from_proto(g.pregrasp_pose), joint_names=list(g.joint_names),
            joint_positions=list(g.joint_positions),
            preshape_joint_positions=list(g.preshape_joint_positions), width_m=g.width_m,
            depth_offset_m=g.depth_offset_m, score=g.score, contact_count=g.contact_count,
            source=ContactGraspOut(
                contact_point_m=[s.contact_point_m.x, s.contact_point_m.y, s.contact_point_m.z],
                approach=[s.approach.x, s.approach.y, s.approach.z],
                baseline=[s.baseline.x, s.baseline.y, s.baseline.z], width_m=s.width_m,
                contact_probability=s.contact_probability, instance_id=s.instance_id,
                point_index=s.point_index))


class TimingsOut(BaseModel):
    stage_ms: dict[str, float]
    total_ms: float


class PlanGraspOut(BaseModel):
    request_id: str
    mode: str
    ranking: Literal["unspecified", "cgr_probability", "scorer", "cgr_type_prior",
                     "scorer_type_prior"]
    grasps: list[HandGraspOut]
    candidates_generated: int
    candidates_rejected: int
    scene_id: str = ""
    target_instance_id: int = 0
    empty_reason: str = ""
    scorer_model_version: str = ""
    timings: TimingsOut

    @classmethod
    def from_proto(cls, r: grasp_pb2.PlanGraspResponse) -> PlanGraspOut:
        return cls(request_id=r.request_id, mode=_MODE_NAMES.get(r.mode, "unspecified"),
                   ranking=_RANKING[r.ranking],  # type: ignore[arg-type]
                   grasps=[HandGraspOut.from_proto(g) for g in r.grasps],
                   candidates_generated=r.candidates_generated,
                   candidates_rejected=r.candidates_rejected, scene_id=r.scene_id,
                   target_instance_id=r.target.instance_id, empty_reason=r.empty_reason,
                   scorer_model_version=r.scorer_model_version,
                   timings=TimingsOut(stage_ms=dict(r.timings.stage_ms),
                                      total_ms=r.timings.total_ms))


class PlanSummaryOut(BaseModel):
    request_id: str
    planned_at: str  # ISO 8601, UTC
    hand: str
    mode: str
    grasps: int
    size_bytes: int
    links: dict[str, str]

    @classmethod
    def from_summary(cls, s: PlanSummary) -> PlanSummaryOut:
        base = plan_path(s.request_id)
        return cls(request_id=s.request_id,
                   planned_at=datetime.fromtimestamp(s.created_unix_s, UTC).isoformat(),
                   hand=s.hand, mode=s.mode, grasps=s.n_grasps, size_bytes=s.size_bytes,
                   links={"plan": base, "viewer": f"{base}/viewer", "request": f"{base}/request"})


class GraspTypeOut(BaseModel):
    name: str
    feix_id: int
    feix_name: str
    min_width_m: float
    max_width_m: float
    contact_links: list[str]


class HandOut(BaseModel):
    name: str
    origin: str
    base_link: str
    joint_names: list[str]
    actuated_joint_names: list[str]
    min_width_m: float
    max_width_m: float
    grasp_types: list[GraspTypeOut]

    @classmethod
    def from_proto(cls, h: types_pb2.HandInfo) -> HandOut:
        return cls(name=h.name, origin=h.origin, base_link=h.base_link,
                   joint_names=list(h.joint_names),
                   actuated_joint_names=list(h.actuated_joint_names),
                   min_width_m=h.min_width_m, max_width_m=h.max_width_m,
                   grasp_types=[GraspTypeOut(name=t.name, feix_id=t.feix_id,
                                             feix_name=t.feix_name, min_width_m=t.min_width_m,
                                             max_width_m=t.max_width_m,
                                             contact_links=list(t.contact_links))
                                for t in h.grasp_types])


class HandDetailOut(HandOut):
    urdf: str
    spec_yaml: str

    @classmethod
    def from_get_hand(cls, r: mapper_pb2.GetHandResponse) -> HandDetailOut:
        return cls(**HandOut.from_proto(r.hand).model_dump(), urdf=r.urdf, spec_yaml=r.spec_yaml)




class GraspTypeUsage(BaseModel):
    name: str
    feix_id: int
    feix_name: str
    hands: list[str]


def grasp_type_usage(hands: list[types_pb2.HandInfo]) -> list[GraspTypeUsage]:
    """Invert hands -> types into types -> hands, ordered by Feix number."""
    usage: dict[str, GraspTypeUsage] = {}
    for h in hands:
        for t in h.grasp_types:
            entry = usage.setdefault(t.name, GraspTypeUsage(name=t.name, feix_id=t.feix_id,
                                                            feix_name=t.feix_name, hands=[]))
            entry.hands.append(h.name)
    return sorted(usage.values(), key=lambda u: (u.feix_id, u.name))


# --- knowledge (the reasoner's RAG store) ------------------------------------------------------
Text = Annotated[str, Field(max_length=2000)]


class GraspTypeRecordIn(Strict):
    name: Text
    feix_id: Annotated[int, Field(ge=0, le=33)] = 0
    functional_intent: Text
    active_fingers: Annotated[list[Text], Field(max_length=64)] = []
    contact_constraints: Text = ""
    use_cases: Annotated[list[Text], Field(max_length=64)] = []
    hands: list[str] = Field(default=[], description="read-only: ignored on input, filled "
                             "from the hand registry on output")


class GraspExampleRecordIn(Strict):
    object: Text
    task: Text
    functional_part: Text
    grasp_type: Text = Field(description="Feix name ('Medium Wrap', 'Ring') or number")
    reason: Text = ""


class KnowledgeRecordIn(Strict):
    id: Annotated[str, Field(max_length=128)] = Field(
        default="", description="empty: the store assigns one; an existing id is replaced")
    grasp_type: GraspTypeRecordIn | None = None
    grasp_example: GraspExampleRecordIn | None = None

    def to_proto(self, where: str) -> reasoner_pb2.KnowledgeRecord:
        if (self.grasp_type is None) == (self.grasp_example is None):
            raise InvalidArgumentError.single(where, "set exactly one of grasp_type, "
                                              "grasp_example")
        msg = reasoner_pb2.KnowledgeRecord(id=self.id)
        if self.grasp_type is not None:
            t = self.grasp_type
            msg.grasp_type.CopyFrom(reasoner_pb2.GraspTypeRecord(
                name=t.name, feix_id=t.feix_id, functional_intent=t.functional_intent,
                active_fingers=t.active_fingers, contact_constraints=t.contact_constraints,
                use_cases=t.use_cases))
        else:
            assert self.grasp_example is not None
            x = self.grasp_example
            msg.grasp_example.CopyFrom(reasoner_pb2.GraspExampleRecord(
                object=x.object, task=x.task, functional_part=x.functional_part,
                grasp_type=x.grasp_type, reason=x.reason))
        return msg

    @classmethod
    def from_proto(cls, r: reasoner_pb2.KnowledgeRecord) -> KnowledgeRecordIn:
        if r.WhichOneof("record") == "grasp_type":
            t = r.grasp_type
            return cls(id=r.id, grasp_type=GraspTypeRecordIn(
                name=t.name, feix_id=t.feix_id, functional_intent=t.functional_intent,
                active_fingers=list(t.active_fingers), contact_constraints=t.contact_constraints,
                use_cases=list(t.use_cases), hands=list(t.hands)))
        x = r.grasp_example
        return cls(id=r.id, grasp_example=GraspExampleRecordIn(
            object=x.object, task=x.task, functional_part=x.functional_part,
            grasp_type=x.grasp_type, reason=x.reason))


class KnowledgeIn(Strict):
    records: Annotated[list[KnowledgeRecordIn], Field(min_length=1, max_length=1000)]

    def to_proto(self) -> reasoner_pb2.AddKnowledgeRequest:
        return reasoner_pb2.AddKnowledgeRequest(
            records=[r.to_proto(f"records[{i}]") for i, r in enumerate(self.records)])


class KnowledgeAddedOut(BaseModel):
    request_id: str
    ids: list[str]
    total_records: int


class KnowledgeHitOut(BaseModel):
    record: KnowledgeRecordIn
    similarity: float = Field(description="cosine similarity in [-1, 1]")


class KnowledgeSearchOut(BaseModel):
    request_id: str
    hits: list[KnowledgeHitOut]
