from adavlg.v1 import types_pb2 as _types_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class ScoreRequest(_message.Message):
    __slots__ = ("hand", "object", "candidates")
    HAND_FIELD_NUMBER: _ClassVar[int]
    OBJECT_FIELD_NUMBER: _ClassVar[int]
    CANDIDATES_FIELD_NUMBER: _ClassVar[int]
    hand: str
    object: _types_pb2.ObjectGeometry
    candidates: _containers.RepeatedCompositeFieldContainer[_types_pb2.HandGrasp]
    def __init__(self, hand: _Optional[str] = ..., object: _Optional[_Union[_types_pb2.ObjectGeometry, _Mapping]] = ..., candidates: _Optional[_Iterable[_Union[_types_pb2.HandGrasp, _Mapping]]] = ...) -> None: ...

class ScoreResponse(_message.Message):
    __slots__ = ("request_id", "stability", "contact_counts", "model_version", "timings")
    REQUEST_ID_FIELD_NUMBER: _ClassVar[int]
    STABILITY_FIELD_NUMBER: _ClassVar[int]
    CONTACT_COUNTS_FIELD_NUMBER: _ClassVar[int]
    MODEL_VERSION_FIELD_NUMBER: _ClassVar[int]
    TIMINGS_FIELD_NUMBER: _ClassVar[int]
    request_id: str
    stability: _types_pb2.NdArray
    contact_counts: _types_pb2.NdArray
    model_version: str
    timings: _types_pb2.Timings
    def __init__(self, request_id: _Optional[str] = ..., stability: _Optional[_Union[_types_pb2.NdArray, _Mapping]] = ..., contact_counts: _Optional[_Union[_types_pb2.NdArray, _Mapping]] = ..., model_version: _Optional[str] = ..., timings: _Optional[_Union[_types_pb2.Timings, _Mapping]] = ...) -> None: ...
