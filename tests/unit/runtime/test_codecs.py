from __future__ import annotations

import numpy as np
import pytest

from adavlg import codecs
from adavlg.v1 import types_pb2 as pb


@pytest.mark.parametrize("dtype", ["float32", "float64", "uint8", "uint16", "int32", "int64",
                                   "bool"])
def test_roundtrip_every_dtype(dtype: str) -> None:
    arr = (np.arange(24).reshape(2, 3, 4) % 2).astype(dtype)
    out = codecs.from_ndarray(codecs.to_ndarray(arr), "x")
    assert out.dtype == arr.dtype and out.shape == arr.shape
    np.testing.assert_array_equal(out, arr)


def test_big_endian_input_is_packed_little_endian() -> None:
    arr = np.arange(4, dtype=">f4")
    msg = codecs.to_ndarray(arr)
    assert msg.data == np.arange(4, dtype="<f4").tobytes()


def test_wrong_byte_length_names_the_field() -> None:
    msg = codecs.to_ndarray(np.zeros((4, 3), np.float32))
    msg.data = msg.data[:-4]
    with pytest.raises(codecs.InvalidArgumentError) as err:
        codecs.from_ndarray(msg, "interface.object.points_m")
    assert err.value.violations[0].field == "interface.object.points_m.data"
    assert "44" in err.value.violations[0].description


def test_unknown_dtype_names_the_field() -> None:
    msg = pb.NdArray(data=b"\0" * 8, dtype=42, shape=[2])
    with pytest.raises(codecs.InvalidArgumentError) as err:
        codecs.from_ndarray(msg, "depth")
    assert err.value.violations[0].field == "depth.dtype"


def test_shape_pattern_and_dtype_whitelist() -> None:
    msg = codecs.to_ndarray(np.zeros((5, 2), np.float32))
    with pytest.raises(codecs.InvalidArgumentError, match=r"expected \[N, 3\]"):
        codecs.from_ndarray(msg, "p", shape=(None, 3))
    with pytest.raises(codecs.InvalidArgumentError, match="DATA_TYPE_FLOAT64"):
        codecs.from_ndarray(msg, "p", dtypes=["float64"])


def test_hostile_shape_is_rejected_without_allocating() -> None:
    msg = pb.NdArray(data=b"", dtype=pb.DATA_TYPE_FLOAT32, shape=[1 << 40, 1 << 40])
    with pytest.raises(codecs.InvalidArgumentError, match="exceeds"):
        codecs.from_ndarray(msg, "p")


def test_nonfinite_policy() -> None:
    msg = codecs.to_ndarray(np.array([1.0, np.nan], np.float32))
    with pytest.raises(codecs.InvalidArgumentError, match="non-finite"):
        codecs.from_ndarray(msg, "w")
    assert np.isnan(codecs.from_ndarray(msg, "w", allow_nonfinite=True)[1])


def test_pose_roundtrip_and_rigidity() -> None:
    rng = np.random.default_rng(0)
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    R = codecs.quat_xyzw_to_matrix(q)
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape),
                               atol=1e-12)
    q2 = codecs.matrix_to_quat_xyzw(R)
    # q and -q are the same rotation.
    np.testing.assert_allclose(np.abs(np.sum(q * q2, axis=1)), 1.0, atol=1e-9)
    T = np.eye(4)
    T[:3, :3] = R[0]
    T[:3, 3] = [0.1, -0.2, 0.3]
    np.testing.assert_allclose(codecs.pose_to_matrix(codecs.matrix_to_pose(T)), T, atol=1e-9)
    bad = pb.Pose(orientation=pb.Quaternion(x=0.5, y=0.5, z=0.5, w=0.9))
    with pytest.raises(codecs.InvalidArgumentError, match="not 1"):
        codecs.pose_to_matrix(bad, "views[0].camera_to_world")


def test_poses_decode_at_once_as_one_by_one_and_every_bad_pose_is_named() -> None:
    rng = np.random.default_rng(1)
    q = rng.normal(size=(30, 4))
    T = np.tile(np.eye(4), (30, 1, 1))
    T[:, :3, :3] = codecs.quat_xyzw_to_matrix(q / np.linalg.norm(q, axis=1, keepdims=True))
    T[:, :3, 3] = rng.normal(size=(30, 3))
    poses = [codecs.matrix_to_pose(t) for t in T]
    batch = codecs.poses_to_matrices(poses, "candidates[{}].base_pose")
    np.testing.assert_allclose(batch, [codecs.pose_to_matrix(p) for p in poses], atol=1e-12)
    np.testing.assert_allclose(batch, T, atol=1e-9)
    assert codecs.poses_to_matrices([], "c[{}]").shape == (0, 4, 4)
    poses[3].position_m.y = float("nan")
    poses[7].orientation.w += 0.5
    with pytest.raises(codecs.InvalidArgumentError) as err:
        codecs.poses_to_matrices(poses, "candidates[{}].base_pose")
    assert [v.field for v in err.value.violations] == [
        "candidates[3].base_pose", "candidates[7].base_pose.orientation"]
    for p in poses:
        p.orientation.x = 2.0
    with pytest.raises(codecs.InvalidArgumentError) as err:
        codecs.poses_to_matrices(poses, "candidates[{}].base_pose")
    assert len(err.value.violations) == codecs.MAX_POSE_VIOLATIONS


def test_an_array_never_set_is_reported_as_required() -> None:
    with pytest.raises(codecs.InvalidArgumentError, match="required") as err:
        codecs.from_ndarray(pb.NdArray(), "object.points_m")
    assert err.value.violations[0].field == "object.points_m"
