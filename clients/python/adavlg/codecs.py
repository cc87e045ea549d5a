"""numpy <-> protobuf codecs for the v1 contract, with validation that names the field.

Shared by the SDK and the services so that both sides agree byte for byte on what an
``NdArray`` means: packed little-endian, C order, ``len(data) == prod(shape) * itemsize``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from urllib.parse import quote, unquote

import numpy as np

from adavlg.v1 import types_pb2 as pb

_DTYPE_TO_ENUM: dict[np.dtype, int] = {
    np.dtype("<f4"): pb.DATA_TYPE_FLOAT32,
    np.dtype("<f8"): pb.DATA_TYPE_FLOAT64,
    np.dtype("u1"): pb.DATA_TYPE_UINT8,
    np.dtype("<u2"): pb.DATA_TYPE_UINT16,
    np.dtype("<i4"): pb.DATA_TYPE_INT32,
    np.dtype("<i8"): pb.DATA_TYPE_INT64,
    np.dtype("?"): pb.DATA_TYPE_BOOL,
}
_ENUM_TO_DTYPE: dict[int, np.dtype] = {v: k for k, v in _DTYPE_TO_ENUM.items()}

# Largest array the codec will build; guards against a shape field that asks for terabytes.
MAX_ELEMENTS = 1 << 28


@dataclass(frozen=True)
class FieldViolation:
    """One invalid field of a request: a dotted path (``views[2].depth.shape``) and why."""

    field: str
    description: str


class InvalidArgumentError(ValueError):
    """A request field is malformed; carries every violation found."""

    def __init__(self, violations: Sequence[FieldViolation]) -> None:
        self.violations = list(violations)
        super().__init__("; ".join(f"{v.field}: {v.description}" for v in self.violations))

    @classmethod
    def single(cls, field: str, description: str) -> InvalidArgumentError:
        return cls([FieldViolation(field, description)])


def dtype_name(enum_value: int) -> str:
    return pb.DataType.Name(enum_value) if enum_value in pb.DataType.values() else str(enum_value)


def to_ndarray(array: np.ndarray | Sequence, dtype: np.dtype | str | None = None) -> pb.NdArray:
    """Pack a numpy array (optionally cast to ``dtype``) into an ``NdArray``."""
    arr = np.asarray(array, dtype=dtype)
    little = arr.dtype.newbyteorder("<") if arr.dtype.byteorder == ">" else arr.dtype
    key = np.dtype(little)
    if key not in _DTYPE_TO_ENUM:
        raise TypeError(f"dtype {arr.dtype} has no NdArray encoding; use one of "
                        f"{sorted(str(d) for d in _DTYPE_TO_ENUM)}")
    arr = np.ascontiguousarray(arr, dtype=key)
    return pb.NdArray(data=arr.tobytes(), dtype=_DTYPE_TO_ENUM[key], shape=list(arr.shape))


def from_ndarray(
    msg: pb.NdArray,
    field: str,
    *,
    dtypes: Sequence[str] | None = None,
    shape: Sequence[int | None] | None = None,
    allow_nonfinite: bool = False,
    allow_empty: bool = True,
) -> np.ndarray:
    """Decode and validate an ``NdArray``; raise ``InvalidArgumentError`` naming ``field``.

    ``shape`` is a pattern where ``None`` matches any extent, e.g. ``(None, 3)`` for points.
    ``allow_nonfinite`` only matters for float arrays (depth may carry NaN for "missing").
    The returned array is read-only and aliases the message bytes (no copy).
    """
    if msg.dtype == pb.DATA_TYPE_UNSPECIFIED and not msg.data and not msg.shape:
        raise InvalidArgumentError.single(field, "required: an NdArray with dtype, shape, data")
    if msg.dtype not in _ENUM_TO_DTYPE:
        raise InvalidArgumentError.single(
            f"{field}.dtype", f"unknown dtype {dtype_name(msg.dtype)}; expected one of "
            f"{[pb.DataType.Name(v) for v in _ENUM_TO_DTYPE]}")
    dt = _ENUM_TO_DTYPE[msg.dtype]
    if dtypes is not None and dt not in {np.dtype(d) for d in dtypes}:
        expected_names = [pb.DataType.Name(_DTYPE_TO_ENUM[np.dtype(d)]) for d in dtypes]
        raise InvalidArgumentError.single(
            f"{field}.dtype",
            f"got {pb.DataType.Name(msg.dtype)}, expected one of {expected_names}")
    dims = list(msg.shape)
    if any(d < 0 for d in dims):
        raise InvalidArgumentError.single(f"{field}.shape", f"negative extent in {dims}")
    count = math.prod(dims)  # exact Python ints: a hostile shape cannot overflow
    if count > MAX_ELEMENTS:
        raise InvalidArgumentError.single(f"{field}.shape",
                                          f"{dims} exceeds {MAX_ELEMENTS} elements")
    expected = count * dt.itemsize
    if len(msg.data) != expected:
        raise InvalidArgumentError.single(
            f"{field}.data", f"byte length {len(msg.data)} does not match shape {dims} x "
            f"{dt.itemsize} B ({expected} B expected)")
    if shape is not None and (len(dims) != len(shape) or any(
            s is not None and s != d for s, d in zip(shape, dims, strict=False))):
        pattern = "[" + ", ".join("N" if s is None else str(s) for s in shape) + "]"
        raise InvalidArgumentError.single(f"{field}.shape", f"got {dims}, expected {pattern}")
    if not allow_empty and count == 0:
        raise InvalidArgumentError.single(field, "must not be empty")
    arr = np.frombuffer(msg.data, dtype=dt, count=count).reshape(dims)
    if not allow_nonfinite and dt.kind == "f" and not np.isfinite(arr).all():
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise InvalidArgumentError.single(field, f"{bad} non-finite value(s) (NaN/inf not allowed)")
    return arr


def is_set(msg: pb.NdArray) -> bool:
    """True when an optional NdArray field carries an array (any non-default content)."""
    return bool(msg.shape) or bool(msg.data) or msg.dtype != pb.DATA_TYPE_UNSPECIFIED


# --- poses --------------------------------------------------------------------------------------

def quat_xyzw_to_matrix(q: np.ndarray) -> np.ndarray:
    """Unit quaternions [..., 4] (x, y, z, w) -> rotation matrices [..., 3, 3]."""
    q = np.asarray(q, dtype=np.float64)
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def matrix_to_quat_xyzw(R: np.ndarray) -> np.ndarray:
    """Rotation matrices [..., 3, 3] -> unit quaternions [..., 4] (x, y, z, w), w >= 0."""
    R = np.asarray(R, dtype=np.float64)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    # Shepperd's method, branch chosen per element by the largest diagonal term (stable).
    t = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22,
                  1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    k = np.argmax(t, axis=-1)
    s = np.sqrt(np.maximum(np.take_along_axis(t, k[..., None], -1)[..., 0], 1e-12)) * 2
    r21, r12 = R[..., 2, 1], R[..., 1, 2]
    r02, r20 = R[..., 0, 2], R[..., 2, 0]
    r10, r01 = R[..., 1, 0], R[..., 0, 1]
    cand = np.stack([
        np.stack([(r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s, s / 4], -1),
        np.stack([s / 4, (r01 + r10) / s, (r02 + r20) / s, (r21 - r12) / s], -1),
        np.stack([(r01 + r10) / s, s / 4, (r12 + r21) / s, (r02 - r20) / s], -1),
        np.stack([(r02 + r20) / s, (r12 + r21) / s, s / 4, (r10 - r01) / s], -1),
    ], -2)
    q = np.take_along_axis(cand, k[..., None, None], -2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., 3:4] < 0, -q, q)


MAX_POSE_VIOLATIONS = 10  # a request with a thousand bad poses gets the first ten named


def poses_to_matrices(poses: Sequence[pb.Pose], field: str = "poses[{}]", *,
                      tol: float = 1e-3) -> np.ndarray:
    """``Pose`` x N -> [N, 4, 4] homogeneous matrices, checked as `pose_to_matrix` checks one
    pose but in one numpy pass over all of them. ``field`` is the path of pose k with ``{}``
    for k (``"candidates[{}].base_pose"``); the error names every bad pose (up to
    ``MAX_POSE_VIOLATIONS``)."""
    vals = np.array([(p.position_m.x, p.position_m.y, p.position_m.z, p.orientation.x,
                      p.orientation.y, p.orientation.z, p.orientation.w) for p in poses],
                    dtype=np.float64).reshape(-1, 7)
    finite = np.isfinite(vals).all(axis=1)
    norm = np.linalg.norm(vals[:, 3:], axis=1)
    bad = np.flatnonzero(~finite | (np.abs(norm - 1.0) > tol))
    if len(bad):
        raise InvalidArgumentError([
            FieldViolation(field.format(k), "non-finite position or orientation") if not finite[k]
            else FieldViolation(f"{field.format(k)}.orientation",
                                f"quaternion norm {norm[k]:.6f} is not 1 (not a rigid rotation)")
            for k in bad[:MAX_POSE_VIOLATIONS]])
    T = np.tile(np.eye(4), (len(vals), 1, 1))
    T[:, :3, :3] = quat_xyzw_to_matrix(vals[:, 3:] / norm[:, None])
    T[:, :3, 3] = vals[:, :3]
    return T


def pose_to_matrix(pose: pb.Pose, field: str = "pose", *, tol: float = 1e-3) -> np.ndarray:
    """``Pose`` -> 4x4 homogeneous matrix; rejects a non-unit quaternion or non-finite values."""
    return poses_to_matrices([pose], field.replace("{", "{{").replace("}", "}}"), tol=tol)[0]


def matrix_to_pose(T: np.ndarray) -> pb.Pose:
    """4x4 homogeneous matrix -> ``Pose``."""
    T = np.asarray(T, dtype=np.float64)
    q = matrix_to_quat_xyzw(T[:3, :3])
    return pb.Pose(position_m=pb.Vec3(x=T[0, 3], y=T[1, 3], z=T[2, 3]),
                   orientation=pb.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))


def vec3(v: Sequence[float] | np.ndarray) -> pb.Vec3:
    x, y, z = (float(c) for c in v)
    return pb.Vec3(x=x, y=y, z=z)


def vec3_to_array(v: pb.Vec3) -> np.ndarray:
    return np.array([v.x, v.y, v.z], dtype=np.float64)


# --- URLs ---------------------------------------------------------------------------------------
def plan_path(request_id: str) -> str:
    """``/v1/grasps/<request id>``, the id percent-encoded whole: "/" as %2F so it is not read
    as a path step, and "." as %2E so "." and ".." survive URL normalisation."""
    return "/v1/grasps/" + quote(request_id, safe="").replace(".", "%2E")


def plan_file_stem(request_id: str) -> str:
    """``plan-<request id>`` with every character but letters, digits, "." "_" "-" replaced:
    a file name for a client's id that can never be a path of its own."""
    return "plan-" + re.sub(r"[^A-Za-z0-9._-]", "_", request_id)


def plan_id_from_path(raw_path: str) -> tuple[str, str]:
    """(request id, view) of a raw (still percent-encoded) ``/v1/grasps/<id>[/viewer|/request]``
    path; view "" is the plan itself. Only a literal "/" ends the id, never an encoded one."""
    rest = raw_path.split("?", 1)[0].removeprefix("/v1/grasps/")
    head, _, last = rest.rpartition("/")
    if head and last in ("viewer", "request"):
        return unquote(head), last
    return unquote(rest), ""
