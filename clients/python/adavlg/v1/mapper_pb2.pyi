from adavlg.v1 import types_pb2 as _types_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class MapRequest(_message.Message):
    __slots__ = ("hand", "interface", "scene_points_m", "table_z_m", "constraints", "depths_m")
    HAND_FIELD_NUMBER: _ClassVar[int]
    INTERFACE_FIELD_NUMBER: _ClassVar[int]
    SCENE_POINTS_M_FIELD_NUMBER: _ClassVar[int]
    TABLE_Z_M_FIELD_NUMBER: _ClassVar[int]
    CONSTRAINTS_FIELD_NUMBER: _ClassVar[int]
    DEPTHS_M_FIELD_NUMBER: _ClassVar[int]
    hand: str
    interface: _types_pb2.GraspInterface
    scene_points_m: _types_pb2.NdArray
    table_z_m: float
    constraints: _types_pb2.GraspConstraints
    depths_m: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, hand: _Optional[str] = ..., interface: _Optional[_Union[_types_pb2.GraspInterface, _Mapping]] = ..., scene_points_m: _Optional[_Union[_types_pb2.NdArray, _Mapping]] = ..., table_z_m: _Optional[float] = ..., constraints: _Optional[_Union[_types_pb2.GraspConstraints, _Mapping]] = ..., depths_m: _Optional[_Iterable[float]] = ...) -> None: ...

class MapStats(_message.Message):
    __slots__ = ("generated", "rejected_constraints", "rejected_collision", "returned")
    GENERATED_FIELD_NUMBER: _ClassVar[int]
    REJECTED_CONSTRAINTS_FIELD_NUMBER: _ClassVar[int]
    REJECTED_COLLISION_FIELD_NUMBER: _ClassVar[int]
    RETURNED_FIELD_NUMBER: _ClassVar[int]
    generated: int
    rejected_constraints: int
    rejected_collision: int
    returned: int
    def __init__(self, generated: _Optional[int] = ..., rejected_constraints: _Optional[int] = ..., rejected_collision: _Optional[int] = ..., returned: _Optional[int] = ...) -> None: ...

class MapResponse(_message.Message):
    __slots__ = ("request_id", "grasps", "stats", "ranking", "timings")
    REQUEST_ID_FIELD_NUMBER: _ClassVar[int]
    GRASPS_FIELD_NUMBER: _ClassVar[int]
    STATS_FIELD_NUMBER: _ClassVar[int]
    RANKING_FIELD_NUMBER: _ClassVar[int]
    TIMINGS_FIELD_NUMBER: _ClassVar[int]
    request_id: str
    grasps: _containers.RepeatedCompositeFieldContainer[_types_pb2.HandGrasp]
    stats: MapStats
    ranking: _types_pb2.Ranking
    timings: _types_pb2.Timings
    def __init__(self, request_id: _Optional[str] = ..., grasps: _Optional[_Iterable[_Union[_types_pb2.HandGrasp, _Mapping]]] = ..., stats: _Optional[_Union[MapStats, _Mapping]] = ..., ranking: _Optional[_Union[_types_pb2.Ranking, str]] = ..., timings: _Optional[_Union[_types_pb2.Timings, _Mapping]] = ...) -> None: ...

class ListHandsRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class ListHandsResponse(_message.Message):
    __slots__ = ("hands",)
    HANDS_FIELD_NUMBER: _ClassVar[int]
    hands: _containers.RepeatedCompositeFieldContainer[_types_pb2.HandInfo]
    def __init__(self, hands: _Optional[_Iterable[_Union[_types_pb2.HandInfo, _Mapping]]] = ...) -> None: ...

class GetHandRequest(_message.Message):
    __slots__ = ("name",)
    NAME_FIELD_NUMBER: _ClassVar[int]
    name: str
    def __init__(self, name: _Optional[str] = ...) -> None: ...

class GetHandResponse(_message.Message):
    __slots__ = ("hand", "urdf", "spec_yaml")
    HAND_FIELD_NUMBER: _ClassVar[int]
    URDF_FIELD_NUMBER: _ClassVar[int]
    SPEC_YAML_FIELD_NUMBER: _ClassVar[int]
    hand: _types_pb2.HandInfo
    urdf: str
    spec_yaml: str
    def __init__(self, hand: _Optional[_Union[_types_pb2.HandInfo, _Mapping]] = ..., urdf: _Optional[str] = ..., spec_yaml: _Optional[str] = ...) -> None: ...
