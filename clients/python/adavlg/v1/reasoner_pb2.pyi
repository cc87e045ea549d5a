from adavlg.v1 import types_pb2 as _types_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class ReasonerBackend(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    REASONER_BACKEND_UNSPECIFIED: _ClassVar[ReasonerBackend]
    REASONER_BACKEND_RETRIEVAL: _ClassVar[ReasonerBackend]
    REASONER_BACKEND_OPENAI: _ClassVar[ReasonerBackend]

class KnowledgeKind(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    KNOWLEDGE_KIND_UNSPECIFIED: _ClassVar[KnowledgeKind]
    KNOWLEDGE_KIND_GRASP_TYPE: _ClassVar[KnowledgeKind]
    KNOWLEDGE_KIND_GRASP_EXAMPLE: _ClassVar[KnowledgeKind]
REASONER_BACKEND_UNSPECIFIED: ReasonerBackend
REASONER_BACKEND_RETRIEVAL: ReasonerBackend
REASONER_BACKEND_OPENAI: ReasonerBackend
KNOWLEDGE_KIND_UNSPECIFIED: KnowledgeKind
KNOWLEDGE_KIND_GRASP_TYPE: KnowledgeKind
KNOWLEDGE_KIND_GRASP_EXAMPLE: KnowledgeKind

class InferRequest(_message.Message):
    __slots__ = ("instruction", "hand", "object_candidates", "backend")
    INSTRUCTION_FIELD_NUMBER: _ClassVar[int]
    HAND_FIELD_NUMBER: _ClassVar[int]
    OBJECT_CANDIDATES_FIELD_NUMBER: _ClassVar[int]
    BACKEND_FIELD_NUMBER: _ClassVar[int]
    instruction: str
    hand: str
    object_candidates: _containers.RepeatedScalarFieldContainer[str]
    backend: ReasonerBackend
    def __init__(self, instruction: _Optional[str] = ..., hand: _Optional[str] = ..., object_candidates: _Optional[_Iterable[str]] = ..., backend: _Optional[_Union[ReasonerBackend, str]] = ...) -> None: ...

class ReasoningStep(_message.Message):
    __slots__ = ("name", "answer", "evidence_ids", "confidence")
    NAME_FIELD_NUMBER: _ClassVar[int]
    ANSWER_FIELD_NUMBER: _ClassVar[int]
    EVIDENCE_IDS_FIELD_NUMBER: _ClassVar[int]
    CONFIDENCE_FIELD_NUMBER: _ClassVar[int]
    name: str
    answer: str
    evidence_ids: _containers.RepeatedScalarFieldContainer[str]
    confidence: float
    def __init__(self, name: _Optional[str] = ..., answer: _Optional[str] = ..., evidence_ids: _Optional[_Iterable[str]] = ..., confidence: _Optional[float] = ...) -> None: ...

class InferResponse(_message.Message):
    __slots__ = ("request_id", "target_object", "functional_part", "grasp_types", "steps", "confidence", "backend_used", "timings")
    REQUEST_ID_FIELD_NUMBER: _ClassVar[int]
    TARGET_OBJECT_FIELD_NUMBER: _ClassVar[int]
    FUNCTIONAL_PART_FIELD_NUMBER: _ClassVar[int]
    GRASP_TYPES_FIELD_NUMBER: _ClassVar[int]
    STEPS_FIELD_NUMBER: _ClassVar[int]
    CONFIDENCE_FIELD_NUMBER: _ClassVar[int]
    BACKEND_USED_FIELD_NUMBER: _ClassVar[int]
    TIMINGS_FIELD_NUMBER: _ClassVar[int]
    request_id: str
    target_object: str
    functional_part: str
    grasp_types: _containers.RepeatedScalarFieldContainer[str]
    steps: _containers.RepeatedCompositeFieldContainer[ReasoningStep]
    confidence: float
    backend_used: ReasonerBackend
    timings: _types_pb2.Timings
    def __init__(self, request_id: _Optional[str] = ..., target_object: _Optional[str] = ..., functional_part: _Optional[str] = ..., grasp_types: _Optional[_Iterable[str]] = ..., steps: _Optional[_Iterable[_Union[ReasoningStep, _Mapping]]] = ..., confidence: _Optional[float] = ..., backend_used: _Optional[_Union[ReasonerBackend, str]] = ..., timings: _Optional[_Union[_types_pb2.Timings, _Mapping]] = ...) -> None: ...

class GraspTypeRecord(_message.Message):
    __slots__ = ("name", "feix_id", "functional_intent", "active_fingers", "contact_constraints", "use_cases", "hands")
    NAME_FIELD_NUMBER: _ClassVar[int]
    FEIX_ID_FIELD_NUMBER: _ClassVar[int]
    FUNCTIONAL_INTENT_FIELD_NUMBER: _ClassVar[int]
    ACTIVE_FINGERS_FIELD_NUMBER: _ClassVar[int]
    CONTACT_CONSTRAINTS_FIELD_NUMBER: _ClassVar[int]
    USE_CASES_FIELD_NUMBER: _ClassVar[int]
    HANDS_FIELD_NUMBER: _ClassVar[int]
    name: str
    feix_id: int
    functional_intent: str
    active_fingers: _containers.RepeatedScalarFieldContainer[str]
    contact_constraints: str
    use_cases: _containers.RepeatedScalarFieldContainer[str]
    hands: _containers.RepeatedScalarFieldContainer[str]
    def __init__(self, name: _Optional[str] = ..., feix_id: _Optional[int] = ..., functional_intent: _Optional[str] = ..., active_fingers: _Optional[_Iterable[str]] = ..., contact_constraints: _Optional[str] = ..., use_cases: _Optional[_Iterable[str]] = ..., hands: _Optional[_Iterable[str]] = ...) -> None: ...

class GraspExampleRecord(_message.Message):
    __slots__ = ("object", "task", "functional_part", "grasp_type", "reason")
    OBJECT_FIELD_NUMBER: _ClassVar[int]
    TASK_FIELD_NUMBER: _ClassVar[int]
    FUNCTIONAL_PART_FIELD_NUMBER: _ClassVar[int]
    GRASP_TYPE_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    object: str
    task: str
    functional_part: str
    grasp_type: str
    reason: str
    def __init__(self, object: _Optional[str] = ..., task: _Optional[str] = ..., functional_part: _Optional[str] = ..., grasp_type: _Optional[str] = ..., reason: _Optional[str] = ...) -> None: ...

class KnowledgeRecord(_message.Message):
    __slots__ = ("id", "grasp_type", "grasp_example")
    ID_FIELD_NUMBER: _ClassVar[int]
    GRASP_TYPE_FIELD_NUMBER: _ClassVar[int]
    GRASP_EXAMPLE_FIELD_NUMBER: _ClassVar[int]
    id: str
    grasp_type: GraspTypeRecord
    grasp_example: GraspExampleRecord
    def __init__(self, id: _Optional[str] = ..., grasp_type: _Optional[_Union[GraspTypeRecord, _Mapping]] = ..., grasp_example: _Optional[_Union[GraspExampleRecord, _Mapping]] = ...) -> None: ...

class SearchKnowledgeRequest(_message.Message):
    __slots__ = ("query", "kind", "top_k")
    QUERY_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    TOP_K_FIELD_NUMBER: _ClassVar[int]
    query: str
    kind: KnowledgeKind
    top_k: int
    def __init__(self, query: _Optional[str] = ..., kind: _Optional[_Union[KnowledgeKind, str]] = ..., top_k: _Optional[int] = ...) -> None: ...

class KnowledgeHit(_message.Message):
    __slots__ = ("record", "similarity")
    RECORD_FIELD_NUMBER: _ClassVar[int]
    SIMILARITY_FIELD_NUMBER: _ClassVar[int]
    record: KnowledgeRecord
    similarity: float
    def __init__(self, record: _Optional[_Union[KnowledgeRecord, _Mapping]] = ..., similarity: _Optional[float] = ...) -> None: ...

class SearchKnowledgeResponse(_message.Message):
    __slots__ = ("request_id", "hits", "timings")
    REQUEST_ID_FIELD_NUMBER: _ClassVar[int]
    HITS_FIELD_NUMBER: _ClassVar[int]
    TIMINGS_FIELD_NUMBER: _ClassVar[int]
    request_id: str
    hits: _containers.RepeatedCompositeFieldContainer[KnowledgeHit]
    timings: _types_pb2.Timings
    def __init__(self, request_id: _Optional[str] = ..., hits: _Optional[_Iterable[_Union[KnowledgeHit, _Mapping]]] = ..., timings: _Optional[_Union[_types_pb2.Timings, _Mapping]] = ...) -> None: ...

class AddKnowledgeRequest(_message.Message):
    __slots__ = ("records",)
    RECORDS_FIELD_NUMBER: _ClassVar[int]
    records: _containers.RepeatedCompositeFieldContainer[KnowledgeRecord]
    def __init__(self, records: _Optional[_Iterable[_Union[KnowledgeRecord, _Mapping]]] = ...) -> None: ...

class AddKnowledgeResponse(_message.Message):
    __slots__ = ("request_id", "ids", "total_records")
    REQUEST_ID_FIELD_NUMBER: _ClassVar[int]
    IDS_FIELD_NUMBER: _ClassVar[int]
    TOTAL_RECORDS_FIELD_NUMBER: _ClassVar[int]
    request_id: str
    ids: _containers.RepeatedScalarFieldContainer[str]
    total_records: int
    def __init__(self, request_id: _Optional[str] = ..., ids: _Optional[_Iterable[str]] = ..., total_records: _Optional[int] = ...) -> None: ...
