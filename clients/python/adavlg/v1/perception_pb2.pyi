from adavlg.v1 import types_pb2 as _types_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class PerceiveOptions(_message.Message):
    __slots__ = ("voxel_size_m", "max_cgrs", "friction_coefficient", "min_width_m", "max_width_m", "skip_descriptors")
    VOXEL_SIZE_M_FIELD_NUMBER: _ClassVar[int]
    MAX_CGRS_FIELD_NUMBER: _ClassVar[int]
    FRICTION_COEFFICIENT_FIELD_NUMBER: _ClassVar[int]
    MIN_WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    MAX_WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    SKIP_DESCRIPTORS_FIELD_NUMBER: _ClassVar[int]
    voxel_size_m: float
    max_cgrs: int
    friction_coefficient: float
    min_width_m: float
    max_width_m: float
    skip_descriptors: bool
    def __init__(self, voxel_size_m: _Optional[float] = ..., max_cgrs: _Optional[int] = ..., friction_coefficient: _Optional[float] = ..., min_width_m: _Optional[float] = ..., max_width_m: _Optional[float] = ..., skip_descriptors: _Optional[bool] = ...) -> None: ...

class PerceiveRequest(_message.Message):
    __slots__ = ("views", "workspace", "options")
    VIEWS_FIELD_NUMBER: _ClassVar[int]
    WORKSPACE_FIELD_NUMBER: _ClassVar[int]
    OPTIONS_FIELD_NUMBER: _ClassVar[int]
    views: _containers.RepeatedCompositeFieldContainer[_types_pb2.CameraView]
    workspace: _types_pb2.Workspace
    options: PerceiveOptions
    def __init__(self, views: _Optional[_Iterable[_Union[_types_pb2.CameraView, _Mapping]]] = ..., workspace: _Optional[_Union[_types_pb2.Workspace, _Mapping]] = ..., options: _Optional[_Union[PerceiveOptions, _Mapping]] = ...) -> None: ...

class SceneInstance(_message.Message):
    __slots__ = ("instance_id", "point_count", "centroid_m", "extent_m", "label", "alternative_labels")
    INSTANCE_ID_FIELD_NUMBER: _ClassVar[int]
    POINT_COUNT_FIELD_NUMBER: _ClassVar[int]
    CENTROID_M_FIELD_NUMBER: _ClassVar[int]
    EXTENT_M_FIELD_NUMBER: _ClassVar[int]
    LABEL_FIELD_NUMBER: _ClassVar[int]
    ALTERNATIVE_LABELS_FIELD_NUMBER: _ClassVar[int]
    instance_id: int
    point_count: int
    centroid_m: _types_pb2.Vec3
    extent_m: _types_pb2.Vec3
    label: str
    alternative_labels: _containers.RepeatedScalarFieldContainer[str]
    def __init__(self, instance_id: _Optional[int] = ..., point_count: _Optional[int] = ..., centroid_m: _Optional[_Union[_types_pb2.Vec3, _Mapping]] = ..., extent_m: _Optional[_Union[_types_pb2.Vec3, _Mapping]] = ..., label: _Optional[str] = ..., alternative_labels: _Optional[_Iterable[str]] = ...) -> None: ...

class PerceiveResponse(_message.Message):
    __slots__ = ("request_id", "scene_id", "points_m", "normals", "colors", "descriptors", "instance_ids", "instances", "cgrs", "table_z_m", "timings", "empty_reason")
    REQUEST_ID_FIELD_NUMBER: _ClassVar[int]
    SCENE_ID_FIELD_NUMBER: _ClassVar[int]
    POINTS_M_FIELD_NUMBER: _ClassVar[int]
    NORMALS_FIELD_NUMBER: _ClassVar[int]
    COLORS_FIELD_NUMBER: _ClassVar[int]
    DESCRIPTORS_FIELD_NUMBER: _ClassVar[int]
    INSTANCE_IDS_FIELD_NUMBER: _ClassVar[int]
    INSTANCES_FIELD_NUMBER: _ClassVar[int]
    CGRS_FIELD_NUMBER: _ClassVar[int]
    TABLE_Z_M_FIELD_NUMBER: _ClassVar[int]
    TIMINGS_FIELD_NUMBER: _ClassVar[int]
    EMPTY_REASON_FIELD_NUMBER: _ClassVar[int]
    request_id: str
    scene_id: str
    points_m: _types_pb2.NdArray
    normals: _types_pb2.NdArray
    colors: _types_pb2.NdArray
    descriptors: _types_pb2.NdArray
    instance_ids: _types_pb2.NdArray
    instances: _containers.RepeatedCompositeFieldContainer[SceneInstance]
    cgrs: _types_pb2.ContactGraspArray
    table_z_m: float
    timings: _types_pb2.Timings
    empty_reason: str
    def __init__(self, request_id: _Optional[str] = ..., scene_id: _Optional[str] = ..., points_m: _Optional[_Union[_types_pb2.NdArray, _Mapping]] = ..., normals: _Optional[_Union[_types_pb2.NdArray, _Mapping]] = ..., colors: _Optional[_Union[_types_pb2.NdArray, _Mapping]] = ..., descriptors: _Optional[_Union[_types_pb2.NdArray, _Mapping]] = ..., instance_ids: _Optional[_Union[_types_pb2.NdArray, _Mapping]] = ..., instances: _Optional[_Iterable[_Union[SceneInstance, _Mapping]]] = ..., cgrs: _Optional[_Union[_types_pb2.ContactGraspArray, _Mapping]] = ..., table_z_m: _Optional[float] = ..., timings: _Optional[_Union[_types_pb2.Timings, _Mapping]] = ..., empty_reason: _Optional[str] = ...) -> None: ...

class GroundRequest(_message.Message):
    __slots__ = ("scene_id", "object_phrase", "part_phrase", "target")
    SCENE_ID_FIELD_NUMBER: _ClassVar[int]
    OBJECT_PHRASE_FIELD_NUMBER: _ClassVar[int]
    PART_PHRASE_FIELD_NUMBER: _ClassVar[int]
    TARGET_FIELD_NUMBER: _ClassVar[int]
    scene_id: str
    object_phrase: str
    part_phrase: str
    target: _types_pb2.TargetSelector
    def __init__(self, scene_id: _Optional[str] = ..., object_phrase: _Optional[str] = ..., part_phrase: _Optional[str] = ..., target: _Optional[_Union[_types_pb2.TargetSelector, _Mapping]] = ...) -> None: ...

class GroundResponse(_message.Message):
    __slots__ = ("request_id", "instance_id", "confidence", "interface", "part_probabilities", "timings", "part", "note", "object_cgrs")
    REQUEST_ID_FIELD_NUMBER: _ClassVar[int]
    INSTANCE_ID_FIELD_NUMBER: _ClassVar[int]
    CONFIDENCE_FIELD_NUMBER: _ClassVar[int]
    INTERFACE_FIELD_NUMBER: _ClassVar[int]
    PART_PROBABILITIES_FIELD_NUMBER: _ClassVar[int]
    TIMINGS_FIELD_NUMBER: _ClassVar[int]
    PART_FIELD_NUMBER: _ClassVar[int]
    NOTE_FIELD_NUMBER: _ClassVar[int]
    OBJECT_CGRS_FIELD_NUMBER: _ClassVar[int]
    request_id: str
    instance_id: int
    confidence: float
    interface: _types_pb2.GraspInterface
    part_probabilities: _types_pb2.NdArray
    timings: _types_pb2.Timings
    part: str
    note: str
    object_cgrs: _types_pb2.ContactGraspArray
    def __init__(self, request_id: _Optional[str] = ..., instance_id: _Optional[int] = ..., confidence: _Optional[float] = ..., interface: _Optional[_Union[_types_pb2.GraspInterface, _Mapping]] = ..., part_probabilities: _Optional[_Union[_types_pb2.NdArray, _Mapping]] = ..., timings: _Optional[_Union[_types_pb2.Timings, _Mapping]] = ..., part: _Optional[str] = ..., note: _Optional[str] = ..., object_cgrs: _Optional[_Union[_types_pb2.ContactGraspArray, _Mapping]] = ...) -> None: ...
