import datetime

from adavlg.v1 import reasoner_pb2 as _reasoner_pb2
from adavlg.v1 import tracker_pb2 as _tracker_pb2
from adavlg.v1 import types_pb2 as _types_pb2
from google.protobuf import timestamp_pb2 as _timestamp_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class GraspMode(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    GRASP_MODE_UNSPECIFIED: _ClassVar[GraspMode]
    GRASP_MODE_INTERFACE: _ClassVar[GraspMode]
    GRASP_MODE_CLUTTERED: _ClassVar[GraspMode]
    GRASP_MODE_FUNCTIONAL: _ClassVar[GraspMode]
GRASP_MODE_UNSPECIFIED: GraspMode
GRASP_MODE_INTERFACE: GraspMode
GRASP_MODE_CLUTTERED: GraspMode
GRASP_MODE_FUNCTIONAL: GraspMode

class PlanGraspRequest(_message.Message):
    __slots__ = ("hand", "mode", "interface", "views", "instruction", "target", "constraints", "scene_points_m", "table_z_m", "workspace", "reasoner_backend")
    HAND_FIELD_NUMBER: _ClassVar[int]
    MODE_FIELD_NUMBER: _ClassVar[int]
    INTERFACE_FIELD_NUMBER: _ClassVar[int]
    VIEWS_FIELD_NUMBER: _ClassVar[int]
    INSTRUCTION_FIELD_NUMBER: _ClassVar[int]
    TARGET_FIELD_NUMBER: _ClassVar[int]
    CONSTRAINTS_FIELD_NUMBER: _ClassVar[int]
    SCENE_POINTS_M_FIELD_NUMBER: _ClassVar[int]
    TABLE_Z_M_FIELD_NUMBER: _ClassVar[int]
    WORKSPACE_FIELD_NUMBER: _ClassVar[int]
    REASONER_BACKEND_FIELD_NUMBER: _ClassVar[int]
    hand: str
    mode: GraspMode
    interface: _types_pb2.GraspInterface
    views: _containers.RepeatedCompositeFieldContainer[_types_pb2.CameraView]
    instruction: str
    target: _types_pb2.TargetSelector
    constraints: _types_pb2.GraspConstraints
    scene_points_m: _types_pb2.NdArray
    table_z_m: float
    workspace: _types_pb2.Workspace
    reasoner_backend: _reasoner_pb2.ReasonerBackend
    def __init__(self, hand: _Optional[str] = ..., mode: _Optional[_Union[GraspMode, str]] = ..., interface: _Optional[_Union[_types_pb2.GraspInterface, _Mapping]] = ..., views: _Optional[_Iterable[_Union[_types_pb2.CameraView, _Mapping]]] = ..., instruction: _Optional[str] = ..., target: _Optional[_Union[_types_pb2.TargetSelector, _Mapping]] = ..., constraints: _Optional[_Union[_types_pb2.GraspConstraints, _Mapping]] = ..., scene_points_m: _Optional[_Union[_types_pb2.NdArray, _Mapping]] = ..., table_z_m: _Optional[float] = ..., workspace: _Optional[_Union[_types_pb2.Workspace, _Mapping]] = ..., reasoner_backend: _Optional[_Union[_reasoner_pb2.ReasonerBackend, str]] = ...) -> None: ...

class TargetInfo(_message.Message):
    __slots__ = ("instance_id", "object", "functional_part", "grasp_types", "steps", "confidence")
    INSTANCE_ID_FIELD_NUMBER: _ClassVar[int]
    OBJECT_FIELD_NUMBER: _ClassVar[int]
    FUNCTIONAL_PART_FIELD_NUMBER: _ClassVar[int]
    GRASP_TYPES_FIELD_NUMBER: _ClassVar[int]
    STEPS_FIELD_NUMBER: _ClassVar[int]
    CONFIDENCE_FIELD_NUMBER: _ClassVar[int]
    instance_id: int
    object: str
    functional_part: str
    grasp_types: _containers.RepeatedScalarFieldContainer[str]
    steps: _containers.RepeatedCompositeFieldContainer[_reasoner_pb2.ReasoningStep]
    confidence: float
    def __init__(self, instance_id: _Optional[int] = ..., object: _Optional[str] = ..., functional_part: _Optional[str] = ..., grasp_types: _Optional[_Iterable[str]] = ..., steps: _Optional[_Iterable[_Union[_reasoner_pb2.ReasoningStep, _Mapping]]] = ..., confidence: _Optional[float] = ...) -> None: ...

class PlanGraspResponse(_message.Message):
    __slots__ = ("request_id", "grasps", "ranking", "mode", "scene_id", "target", "candidates_generated", "candidates_rejected", "timings", "empty_reason", "scorer_model_version")
    REQUEST_ID_FIELD_NUMBER: _ClassVar[int]
    GRASPS_FIELD_NUMBER: _ClassVar[int]
    RANKING_FIELD_NUMBER: _ClassVar[int]
    MODE_FIELD_NUMBER: _ClassVar[int]
    SCENE_ID_FIELD_NUMBER: _ClassVar[int]
    TARGET_FIELD_NUMBER: _ClassVar[int]
    CANDIDATES_GENERATED_FIELD_NUMBER: _ClassVar[int]
    CANDIDATES_REJECTED_FIELD_NUMBER: _ClassVar[int]
    TIMINGS_FIELD_NUMBER: _ClassVar[int]
    EMPTY_REASON_FIELD_NUMBER: _ClassVar[int]
    SCORER_MODEL_VERSION_FIELD_NUMBER: _ClassVar[int]
    request_id: str
    grasps: _containers.RepeatedCompositeFieldContainer[_types_pb2.HandGrasp]
    ranking: _types_pb2.Ranking
    mode: GraspMode
    scene_id: str
    target: TargetInfo
    candidates_generated: int
    candidates_rejected: int
    timings: _types_pb2.Timings
    empty_reason: str
    scorer_model_version: str
    def __init__(self, request_id: _Optional[str] = ..., grasps: _Optional[_Iterable[_Union[_types_pb2.HandGrasp, _Mapping]]] = ..., ranking: _Optional[_Union[_types_pb2.Ranking, str]] = ..., mode: _Optional[_Union[GraspMode, str]] = ..., scene_id: _Optional[str] = ..., target: _Optional[_Union[TargetInfo, _Mapping]] = ..., candidates_generated: _Optional[int] = ..., candidates_rejected: _Optional[int] = ..., timings: _Optional[_Union[_types_pb2.Timings, _Mapping]] = ..., empty_reason: _Optional[str] = ..., scorer_model_version: _Optional[str] = ...) -> None: ...

class TrackGraspRequest(_message.Message):
    __slots__ = ("start", "frame")
    START_FIELD_NUMBER: _ClassVar[int]
    FRAME_FIELD_NUMBER: _ClassVar[int]
    start: PlanGraspRequest
    frame: _tracker_pb2.TrackFrame
    def __init__(self, start: _Optional[_Union[PlanGraspRequest, _Mapping]] = ..., frame: _Optional[_Union[_tracker_pb2.TrackFrame, _Mapping]] = ...) -> None: ...

class TrackGraspResponse(_message.Message):
    __slots__ = ("request_id", "plan", "update")
    REQUEST_ID_FIELD_NUMBER: _ClassVar[int]
    PLAN_FIELD_NUMBER: _ClassVar[int]
    UPDATE_FIELD_NUMBER: _ClassVar[int]
    request_id: str
    plan: PlanGraspResponse
    update: _tracker_pb2.TrackResponse
    def __init__(self, request_id: _Optional[str] = ..., plan: _Optional[_Union[PlanGraspResponse, _Mapping]] = ..., update: _Optional[_Union[_tracker_pb2.TrackResponse, _Mapping]] = ...) -> None: ...

class GetPlanRequest(_message.Message):
    __slots__ = ("request_id", "include_request")
    REQUEST_ID_FIELD_NUMBER: _ClassVar[int]
    INCLUDE_REQUEST_FIELD_NUMBER: _ClassVar[int]
    request_id: str
    include_request: bool
    def __init__(self, request_id: _Optional[str] = ..., include_request: _Optional[bool] = ...) -> None: ...

class GetPlanResponse(_message.Message):
    __slots__ = ("plan", "request", "hand", "planned_at")
    PLAN_FIELD_NUMBER: _ClassVar[int]
    REQUEST_FIELD_NUMBER: _ClassVar[int]
    HAND_FIELD_NUMBER: _ClassVar[int]
    PLANNED_AT_FIELD_NUMBER: _ClassVar[int]
    plan: PlanGraspResponse
    request: PlanGraspRequest
    hand: str
    planned_at: _timestamp_pb2.Timestamp
    def __init__(self, plan: _Optional[_Union[PlanGraspResponse, _Mapping]] = ..., request: _Optional[_Union[PlanGraspRequest, _Mapping]] = ..., hand: _Optional[str] = ..., planned_at: _Optional[_Union[datetime.datetime, _timestamp_pb2.Timestamp, _Mapping]] = ...) -> None: ...
