import datetime

from adavlg.v1 import types_pb2 as _types_pb2
from google.protobuf import timestamp_pb2 as _timestamp_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class TrackState(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    TRACK_STATE_UNSPECIFIED: _ClassVar[TrackState]
    TRACK_STATE_INITIALIZED: _ClassVar[TrackState]
    TRACK_STATE_TRACKING: _ClassVar[TrackState]
    TRACK_STATE_LOST: _ClassVar[TrackState]
    TRACK_STATE_REACQUIRED: _ClassVar[TrackState]
TRACK_STATE_UNSPECIFIED: TrackState
TRACK_STATE_INITIALIZED: TrackState
TRACK_STATE_TRACKING: TrackState
TRACK_STATE_LOST: TrackState
TRACK_STATE_REACQUIRED: TrackState

class TrackInit(_message.Message):
    __slots__ = ("scene_id", "instance_id", "target", "grasps", "reference_views", "workspace")
    SCENE_ID_FIELD_NUMBER: _ClassVar[int]
    INSTANCE_ID_FIELD_NUMBER: _ClassVar[int]
    TARGET_FIELD_NUMBER: _ClassVar[int]
    GRASPS_FIELD_NUMBER: _ClassVar[int]
    REFERENCE_VIEWS_FIELD_NUMBER: _ClassVar[int]
    WORKSPACE_FIELD_NUMBER: _ClassVar[int]
    scene_id: str
    instance_id: int
    target: _types_pb2.ObjectGeometry
    grasps: _containers.RepeatedCompositeFieldContainer[_types_pb2.HandGrasp]
    reference_views: _containers.RepeatedCompositeFieldContainer[_types_pb2.CameraView]
    workspace: _types_pb2.Workspace
    def __init__(self, scene_id: _Optional[str] = ..., instance_id: _Optional[int] = ..., target: _Optional[_Union[_types_pb2.ObjectGeometry, _Mapping]] = ..., grasps: _Optional[_Iterable[_Union[_types_pb2.HandGrasp, _Mapping]]] = ..., reference_views: _Optional[_Iterable[_Union[_types_pb2.CameraView, _Mapping]]] = ..., workspace: _Optional[_Union[_types_pb2.Workspace, _Mapping]] = ...) -> None: ...

class TrackFrame(_message.Message):
    __slots__ = ("seq", "views", "stamp")
    SEQ_FIELD_NUMBER: _ClassVar[int]
    VIEWS_FIELD_NUMBER: _ClassVar[int]
    STAMP_FIELD_NUMBER: _ClassVar[int]
    seq: int
    views: _containers.RepeatedCompositeFieldContainer[_types_pb2.CameraView]
    stamp: _timestamp_pb2.Timestamp
    def __init__(self, seq: _Optional[int] = ..., views: _Optional[_Iterable[_Union[_types_pb2.CameraView, _Mapping]]] = ..., stamp: _Optional[_Union[datetime.datetime, _timestamp_pb2.Timestamp, _Mapping]] = ...) -> None: ...

class TrackRequest(_message.Message):
    __slots__ = ("init", "frame")
    INIT_FIELD_NUMBER: _ClassVar[int]
    FRAME_FIELD_NUMBER: _ClassVar[int]
    init: TrackInit
    frame: TrackFrame
    def __init__(self, init: _Optional[_Union[TrackInit, _Mapping]] = ..., frame: _Optional[_Union[TrackFrame, _Mapping]] = ...) -> None: ...

class TrackResponse(_message.Message):
    __slots__ = ("request_id", "seq", "state", "object_motion", "confidence", "grasps", "dropped_frames", "stamp", "timings")
    REQUEST_ID_FIELD_NUMBER: _ClassVar[int]
    SEQ_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    OBJECT_MOTION_FIELD_NUMBER: _ClassVar[int]
    CONFIDENCE_FIELD_NUMBER: _ClassVar[int]
    GRASPS_FIELD_NUMBER: _ClassVar[int]
    DROPPED_FRAMES_FIELD_NUMBER: _ClassVar[int]
    STAMP_FIELD_NUMBER: _ClassVar[int]
    TIMINGS_FIELD_NUMBER: _ClassVar[int]
    request_id: str
    seq: int
    state: TrackState
    object_motion: _types_pb2.Pose
    confidence: float
    grasps: _containers.RepeatedCompositeFieldContainer[_types_pb2.HandGrasp]
    dropped_frames: int
    stamp: _timestamp_pb2.Timestamp
    timings: _types_pb2.Timings
    def __init__(self, request_id: _Optional[str] = ..., seq: _Optional[int] = ..., state: _Optional[_Union[TrackState, str]] = ..., object_motion: _Optional[_Union[_types_pb2.Pose, _Mapping]] = ..., confidence: _Optional[float] = ..., grasps: _Optional[_Iterable[_Union[_types_pb2.HandGrasp, _Mapping]]] = ..., dropped_frames: _Optional[int] = ..., stamp: _Optional[_Union[datetime.datetime, _timestamp_pb2.Timestamp, _Mapping]] = ..., timings: _Optional[_Union[_types_pb2.Timings, _Mapping]] = ...) -> None: ...
