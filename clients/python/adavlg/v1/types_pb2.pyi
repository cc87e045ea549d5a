import datetime

from google.protobuf import timestamp_pb2 as _timestamp_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class DataType(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    DATA_TYPE_UNSPECIFIED: _ClassVar[DataType]
    DATA_TYPE_FLOAT32: _ClassVar[DataType]
    DATA_TYPE_FLOAT64: _ClassVar[DataType]
    DATA_TYPE_UINT8: _ClassVar[DataType]
    DATA_TYPE_UINT16: _ClassVar[DataType]
    DATA_TYPE_INT32: _ClassVar[DataType]
    DATA_TYPE_INT64: _ClassVar[DataType]
    DATA_TYPE_BOOL: _ClassVar[DataType]

class Ranking(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    RANKING_UNSPECIFIED: _ClassVar[Ranking]
    RANKING_CGR_PROBABILITY: _ClassVar[Ranking]
    RANKING_SCORER: _ClassVar[Ranking]
    RANKING_CGR_TYPE_PRIOR: _ClassVar[Ranking]
    RANKING_SCORER_TYPE_PRIOR: _ClassVar[Ranking]
DATA_TYPE_UNSPECIFIED: DataType
DATA_TYPE_FLOAT32: DataType
DATA_TYPE_FLOAT64: DataType
DATA_TYPE_UINT8: DataType
DATA_TYPE_UINT16: DataType
DATA_TYPE_INT32: DataType
DATA_TYPE_INT64: DataType
DATA_TYPE_BOOL: DataType
RANKING_UNSPECIFIED: Ranking
RANKING_CGR_PROBABILITY: Ranking
RANKING_SCORER: Ranking
RANKING_CGR_TYPE_PRIOR: Ranking
RANKING_SCORER_TYPE_PRIOR: Ranking

class NdArray(_message.Message):
    __slots__ = ("data", "dtype", "shape")
    DATA_FIELD_NUMBER: _ClassVar[int]
    DTYPE_FIELD_NUMBER: _ClassVar[int]
    SHAPE_FIELD_NUMBER: _ClassVar[int]
    data: bytes
    dtype: DataType
    shape: _containers.RepeatedScalarFieldContainer[int]
    def __init__(self, data: _Optional[bytes] = ..., dtype: _Optional[_Union[DataType, str]] = ..., shape: _Optional[_Iterable[int]] = ...) -> None: ...

class Vec3(_message.Message):
    __slots__ = ("x", "y", "z")
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    Z_FIELD_NUMBER: _ClassVar[int]
    x: float
    y: float
    z: float
    def __init__(self, x: _Optional[float] = ..., y: _Optional[float] = ..., z: _Optional[float] = ...) -> None: ...

class Quaternion(_message.Message):
    __slots__ = ("x", "y", "z", "w")
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    Z_FIELD_NUMBER: _ClassVar[int]
    W_FIELD_NUMBER: _ClassVar[int]
    x: float
    y: float
    z: float
    w: float
    def __init__(self, x: _Optional[float] = ..., y: _Optional[float] = ..., z: _Optional[float] = ..., w: _Optional[float] = ...) -> None: ...

class Pose(_message.Message):
    __slots__ = ("position_m", "orientation")
    POSITION_M_FIELD_NUMBER: _ClassVar[int]
    ORIENTATION_FIELD_NUMBER: _ClassVar[int]
    position_m: Vec3
    orientation: Quaternion
    def __init__(self, position_m: _Optional[_Union[Vec3, _Mapping]] = ..., orientation: _Optional[_Union[Quaternion, _Mapping]] = ...) -> None: ...

class Timings(_message.Message):
    __slots__ = ("stage_ms", "total_ms")
    class StageMsEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: float
        def __init__(self, key: _Optional[str] = ..., value: _Optional[float] = ...) -> None: ...
    STAGE_MS_FIELD_NUMBER: _ClassVar[int]
    TOTAL_MS_FIELD_NUMBER: _ClassVar[int]
    stage_ms: _containers.ScalarMap[str, float]
    total_ms: float
    def __init__(self, stage_ms: _Optional[_Mapping[str, float]] = ..., total_ms: _Optional[float] = ...) -> None: ...

class Intrinsics(_message.Message):
    __slots__ = ("fx", "fy", "cx", "cy", "width", "height")
    FX_FIELD_NUMBER: _ClassVar[int]
    FY_FIELD_NUMBER: _ClassVar[int]
    CX_FIELD_NUMBER: _ClassVar[int]
    CY_FIELD_NUMBER: _ClassVar[int]
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_FIELD_NUMBER: _ClassVar[int]
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    def __init__(self, fx: _Optional[float] = ..., fy: _Optional[float] = ..., cx: _Optional[float] = ..., cy: _Optional[float] = ..., width: _Optional[int] = ..., height: _Optional[int] = ...) -> None: ...

class ColorImage(_message.Message):
    __slots__ = ("encoded", "rgb")
    ENCODED_FIELD_NUMBER: _ClassVar[int]
    RGB_FIELD_NUMBER: _ClassVar[int]
    encoded: bytes
    rgb: NdArray
    def __init__(self, encoded: _Optional[bytes] = ..., rgb: _Optional[_Union[NdArray, _Mapping]] = ...) -> None: ...

class CameraView(_message.Message):
    __slots__ = ("camera_id", "color", "depth", "intrinsics", "camera_to_world", "instance_mask", "stamp")
    CAMERA_ID_FIELD_NUMBER: _ClassVar[int]
    COLOR_FIELD_NUMBER: _ClassVar[int]
    DEPTH_FIELD_NUMBER: _ClassVar[int]
    INTRINSICS_FIELD_NUMBER: _ClassVar[int]
    CAMERA_TO_WORLD_FIELD_NUMBER: _ClassVar[int]
    INSTANCE_MASK_FIELD_NUMBER: _ClassVar[int]
    STAMP_FIELD_NUMBER: _ClassVar[int]
    camera_id: str
    color: ColorImage
    depth: NdArray
    intrinsics: Intrinsics
    camera_to_world: Pose
    instance_mask: NdArray
    stamp: _timestamp_pb2.Timestamp
    def __init__(self, camera_id: _Optional[str] = ..., color: _Optional[_Union[ColorImage, _Mapping]] = ..., depth: _Optional[_Union[NdArray, _Mapping]] = ..., intrinsics: _Optional[_Union[Intrinsics, _Mapping]] = ..., camera_to_world: _Optional[_Union[Pose, _Mapping]] = ..., instance_mask: _Optional[_Union[NdArray, _Mapping]] = ..., stamp: _Optional[_Union[datetime.datetime, _timestamp_pb2.Timestamp, _Mapping]] = ...) -> None: ...

class Workspace(_message.Message):
    __slots__ = ("min_m", "max_m")
    MIN_M_FIELD_NUMBER: _ClassVar[int]
    MAX_M_FIELD_NUMBER: _ClassVar[int]
    min_m: Vec3
    max_m: Vec3
    def __init__(self, min_m: _Optional[_Union[Vec3, _Mapping]] = ..., max_m: _Optional[_Union[Vec3, _Mapping]] = ...) -> None: ...

class ContactGrasp(_message.Message):
    __slots__ = ("contact_point_m", "approach", "baseline", "width_m", "contact_probability", "instance_id", "point_index")
    CONTACT_POINT_M_FIELD_NUMBER: _ClassVar[int]
    APPROACH_FIELD_NUMBER: _ClassVar[int]
    BASELINE_FIELD_NUMBER: _ClassVar[int]
    WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    CONTACT_PROBABILITY_FIELD_NUMBER: _ClassVar[int]
    INSTANCE_ID_FIELD_NUMBER: _ClassVar[int]
    POINT_INDEX_FIELD_NUMBER: _ClassVar[int]
    contact_point_m: Vec3
    approach: Vec3
    baseline: Vec3
    width_m: float
    contact_probability: float
    instance_id: int
    point_index: int
    def __init__(self, contact_point_m: _Optional[_Union[Vec3, _Mapping]] = ..., approach: _Optional[_Union[Vec3, _Mapping]] = ..., baseline: _Optional[_Union[Vec3, _Mapping]] = ..., width_m: _Optional[float] = ..., contact_probability: _Optional[float] = ..., instance_id: _Optional[int] = ..., point_index: _Optional[int] = ...) -> None: ...

class ContactGraspArray(_message.Message):
    __slots__ = ("contact_points_m", "approaches", "baselines", "widths_m", "contact_probabilities", "instance_ids", "point_indices")
    CONTACT_POINTS_M_FIELD_NUMBER: _ClassVar[int]
    APPROACHES_FIELD_NUMBER: _ClassVar[int]
    BASELINES_FIELD_NUMBER: _ClassVar[int]
    WIDTHS_M_FIELD_NUMBER: _ClassVar[int]
    CONTACT_PROBABILITIES_FIELD_NUMBER: _ClassVar[int]
    INSTANCE_IDS_FIELD_NUMBER: _ClassVar[int]
    POINT_INDICES_FIELD_NUMBER: _ClassVar[int]
    contact_points_m: NdArray
    approaches: NdArray
    baselines: NdArray
    widths_m: NdArray
    contact_probabilities: NdArray
    instance_ids: NdArray
    point_indices: NdArray
    def __init__(self, contact_points_m: _Optional[_Union[NdArray, _Mapping]] = ..., approaches: _Optional[_Union[NdArray, _Mapping]] = ..., baselines: _Optional[_Union[NdArray, _Mapping]] = ..., widths_m: _Optional[_Union[NdArray, _Mapping]] = ..., contact_probabilities: _Optional[_Union[NdArray, _Mapping]] = ..., instance_ids: _Optional[_Union[NdArray, _Mapping]] = ..., point_indices: _Optional[_Union[NdArray, _Mapping]] = ...) -> None: ...

class ObjectGeometry(_message.Message):
    __slots__ = ("points_m", "normals", "instance_id", "label", "descriptors")
    POINTS_M_FIELD_NUMBER: _ClassVar[int]
    NORMALS_FIELD_NUMBER: _ClassVar[int]
    INSTANCE_ID_FIELD_NUMBER: _ClassVar[int]
    LABEL_FIELD_NUMBER: _ClassVar[int]
    DESCRIPTORS_FIELD_NUMBER: _ClassVar[int]
    points_m: NdArray
    normals: NdArray
    instance_id: int
    label: str
    descriptors: NdArray
    def __init__(self, points_m: _Optional[_Union[NdArray, _Mapping]] = ..., normals: _Optional[_Union[NdArray, _Mapping]] = ..., instance_id: _Optional[int] = ..., label: _Optional[str] = ..., descriptors: _Optional[_Union[NdArray, _Mapping]] = ...) -> None: ...

class GraspInterface(_message.Message):
    __slots__ = ("object", "cgrs", "grasp_types")
    OBJECT_FIELD_NUMBER: _ClassVar[int]
    CGRS_FIELD_NUMBER: _ClassVar[int]
    GRASP_TYPES_FIELD_NUMBER: _ClassVar[int]
    object: ObjectGeometry
    cgrs: ContactGraspArray
    grasp_types: _containers.RepeatedScalarFieldContainer[str]
    def __init__(self, object: _Optional[_Union[ObjectGeometry, _Mapping]] = ..., cgrs: _Optional[_Union[ContactGraspArray, _Mapping]] = ..., grasp_types: _Optional[_Iterable[str]] = ...) -> None: ...

class GraspConstraints(_message.Message):
    __slots__ = ("grasp_types", "min_width_m", "max_width_m", "approach_cone_axis", "max_approach_angle_deg", "max_candidates")
    GRASP_TYPES_FIELD_NUMBER: _ClassVar[int]
    MIN_WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    MAX_WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    APPROACH_CONE_AXIS_FIELD_NUMBER: _ClassVar[int]
    MAX_APPROACH_ANGLE_DEG_FIELD_NUMBER: _ClassVar[int]
    MAX_CANDIDATES_FIELD_NUMBER: _ClassVar[int]
    grasp_types: _containers.RepeatedScalarFieldContainer[str]
    min_width_m: float
    max_width_m: float
    approach_cone_axis: Vec3
    max_approach_angle_deg: float
    max_candidates: int
    def __init__(self, grasp_types: _Optional[_Iterable[str]] = ..., min_width_m: _Optional[float] = ..., max_width_m: _Optional[float] = ..., approach_cone_axis: _Optional[_Union[Vec3, _Mapping]] = ..., max_approach_angle_deg: _Optional[float] = ..., max_candidates: _Optional[int] = ...) -> None: ...

class HandGrasp(_message.Message):
    __slots__ = ("hand", "grasp_type", "base_pose", "joint_names", "joint_positions", "depth_offset_m", "score", "source", "pregrasp_pose", "width_m", "preshape_joint_positions", "contact_count")
    HAND_FIELD_NUMBER: _ClassVar[int]
    GRASP_TYPE_FIELD_NUMBER: _ClassVar[int]
    BASE_POSE_FIELD_NUMBER: _ClassVar[int]
    JOINT_NAMES_FIELD_NUMBER: _ClassVar[int]
    JOINT_POSITIONS_FIELD_NUMBER: _ClassVar[int]
    DEPTH_OFFSET_M_FIELD_NUMBER: _ClassVar[int]
    SCORE_FIELD_NUMBER: _ClassVar[int]
    SOURCE_FIELD_NUMBER: _ClassVar[int]
    PREGRASP_POSE_FIELD_NUMBER: _ClassVar[int]
    WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    PRESHAPE_JOINT_POSITIONS_FIELD_NUMBER: _ClassVar[int]
    CONTACT_COUNT_FIELD_NUMBER: _ClassVar[int]
    hand: str
    grasp_type: str
    base_pose: Pose
    joint_names: _containers.RepeatedScalarFieldContainer[str]
    joint_positions: _containers.RepeatedScalarFieldContainer[float]
    depth_offset_m: float
    score: float
    source: ContactGrasp
    pregrasp_pose: Pose
    width_m: float
    preshape_joint_positions: _containers.RepeatedScalarFieldContainer[float]
    contact_count: int
    def __init__(self, hand: _Optional[str] = ..., grasp_type: _Optional[str] = ..., base_pose: _Optional[_Union[Pose, _Mapping]] = ..., joint_names: _Optional[_Iterable[str]] = ..., joint_positions: _Optional[_Iterable[float]] = ..., depth_offset_m: _Optional[float] = ..., score: _Optional[float] = ..., source: _Optional[_Union[ContactGrasp, _Mapping]] = ..., pregrasp_pose: _Optional[_Union[Pose, _Mapping]] = ..., width_m: _Optional[float] = ..., preshape_joint_positions: _Optional[_Iterable[float]] = ..., contact_count: _Optional[int] = ...) -> None: ...

class GraspTypeInfo(_message.Message):
    __slots__ = ("name", "feix_id", "feix_name", "min_width_m", "max_width_m", "contact_links")
    NAME_FIELD_NUMBER: _ClassVar[int]
    FEIX_ID_FIELD_NUMBER: _ClassVar[int]
    FEIX_NAME_FIELD_NUMBER: _ClassVar[int]
    MIN_WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    MAX_WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    CONTACT_LINKS_FIELD_NUMBER: _ClassVar[int]
    name: str
    feix_id: int
    feix_name: str
    min_width_m: float
    max_width_m: float
    contact_links: _containers.RepeatedScalarFieldContainer[str]
    def __init__(self, name: _Optional[str] = ..., feix_id: _Optional[int] = ..., feix_name: _Optional[str] = ..., min_width_m: _Optional[float] = ..., max_width_m: _Optional[float] = ..., contact_links: _Optional[_Iterable[str]] = ...) -> None: ...

class HandInfo(_message.Message):
    __slots__ = ("name", "joint_names", "actuated_joint_names", "grasp_types", "min_width_m", "max_width_m", "base_link", "origin")
    NAME_FIELD_NUMBER: _ClassVar[int]
    JOINT_NAMES_FIELD_NUMBER: _ClassVar[int]
    ACTUATED_JOINT_NAMES_FIELD_NUMBER: _ClassVar[int]
    GRASP_TYPES_FIELD_NUMBER: _ClassVar[int]
    MIN_WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    MAX_WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    BASE_LINK_FIELD_NUMBER: _ClassVar[int]
    ORIGIN_FIELD_NUMBER: _ClassVar[int]
    name: str
    joint_names: _containers.RepeatedScalarFieldContainer[str]
    actuated_joint_names: _containers.RepeatedScalarFieldContainer[str]
    grasp_types: _containers.RepeatedCompositeFieldContainer[GraspTypeInfo]
    min_width_m: float
    max_width_m: float
    base_link: str
    origin: str
    def __init__(self, name: _Optional[str] = ..., joint_names: _Optional[_Iterable[str]] = ..., actuated_joint_names: _Optional[_Iterable[str]] = ..., grasp_types: _Optional[_Iterable[_Union[GraspTypeInfo, _Mapping]]] = ..., min_width_m: _Optional[float] = ..., max_width_m: _Optional[float] = ..., base_link: _Optional[str] = ..., origin: _Optional[str] = ...) -> None: ...

class TargetSelector(_message.Message):
    __slots__ = ("instance_id", "pixel")
    INSTANCE_ID_FIELD_NUMBER: _ClassVar[int]
    PIXEL_FIELD_NUMBER: _ClassVar[int]
    instance_id: int
    pixel: PixelTarget
    def __init__(self, instance_id: _Optional[int] = ..., pixel: _Optional[_Union[PixelTarget, _Mapping]] = ...) -> None: ...

class PixelTarget(_message.Message):
    __slots__ = ("view_index", "u", "v")
    VIEW_INDEX_FIELD_NUMBER: _ClassVar[int]
    U_FIELD_NUMBER: _ClassVar[int]
    V_FIELD_NUMBER: _ClassVar[int]
    view_index: int
    u: int
    v: int
    def __init__(self, view_index: _Optional[int] = ..., u: _Optional[int] = ..., v: _Optional[int] = ...) -> None: ...
