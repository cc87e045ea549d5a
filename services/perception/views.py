"""Decode and validate ``CameraView`` messages into numpy RGB-D views."""

from __future__ import annotations

import io
import warnings
from dataclasses import dataclass

import numpy as np
from PIL import Image, UnidentifiedImageError

from adavlg.codecs import (
    InvalidArgumentError,
    from_ndarray,
    is_set,
    pose_to_matrix,
    vec3_to_array,
)
from adavlg.v1 import types_pb2
from services.runtime.limits import check_scene_extent


@dataclass
class RgbdView:
    """One calibrated view; depth is metres with NaN where missing."""

    rgb: np.ndarray  # uint8 [H, W, 3]
    depth_m: np.ndarray  # float32 [H, W], NaN = missing
    K: np.ndarray  # [3, 3] pinhole intrinsics, pixels
    T_world_camera: np.ndarray  # [4, 4], OpenCV camera axes
    instance_mask: np.ndarray | None = None  # uint16 [H, W], 0 = background
    camera_id: str = ""

    @property
    def shape(self) -> tuple[int, int]:
        return self.depth_m.shape  # type: ignore[return-value]


def _decode_encoded(data: bytes, field: str, width: int, height: int) -> np.ndarray:
    """PNG/JPEG bytes -> uint8 [H, W, 3], refused before any pixel is decoded unless the header
    says width x height: a few kB can declare gigapixels (a decompression bomb)."""
    try:
        with warnings.catch_warnings():
            # Pillow warns above ~89 Mpx and raises above twice that; either way the image
            # cannot match a depth map that fits in a request, so both are refusals.
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            img = Image.open(io.BytesIO(data))  # reads the header only
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as exc:
        raise InvalidArgumentError.single(
            field, f"image header declares over {Image.MAX_IMAGE_PIXELS} pixels, intrinsics "
            f"say {width}x{height}") from exc
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise InvalidArgumentError.single(field, f"not a PNG/JPEG image: {exc}") from exc
    if img.size != (width, height):
        raise InvalidArgumentError.single(
            field, f"image is {img.size[0]}x{img.size[1]}, intrinsics say {width}x{height}")
    try:
        return np.asarray(img.convert("RGB"))
    except (OSError, ValueError) as exc:  # truncated or corrupt pixel data
        raise InvalidArgumentError.single(field, f"not a PNG/JPEG image: {exc}") from exc


def decode_color(msg: types_pb2.ColorImage, field: str, width: int, height: int) -> np.ndarray:
    kind = msg.WhichOneof("image")
    if kind is None:
        # Colour is optional for geometry; features then see a grey image.
        return np.full((height, width, 3), 128, np.uint8)
    if kind == "encoded":
        rgb = _decode_encoded(msg.encoded, f"{field}.encoded", width, height)
    else:
        rgb = from_ndarray(msg.rgb, f"{field}.rgb", dtypes=("uint8",), shape=(None, None, 3))
    if rgb.shape[:2] != (height, width):
        raise InvalidArgumentError.single(
            field, f"image is {rgb.shape[1]}x{rgb.shape[0]}, intrinsics say {width}x{height}")
    return np.ascontiguousarray(rgb)


def decode_view(msg: types_pb2.CameraView, field: str) -> RgbdView:
    intr = msg.intrinsics
    w, h = int(intr.width), int(intr.height)
    vals = np.array([intr.fx, intr.fy, intr.cx, intr.cy], dtype=np.float64)
    if w <= 0 or h <= 0:
        raise InvalidArgumentError.single(f"{field}.intrinsics", "width and height must be > 0")
    if not np.isfinite(vals).all() or intr.fx <= 0 or intr.fy <= 0:
        raise InvalidArgumentError.single(f"{field}.intrinsics", "fx, fy must be finite and > 0")
    if not is_set(msg.depth):
        raise InvalidArgumentError.single(f"{field}.depth", "required")
    depth = from_ndarray(msg.depth, f"{field}.depth", dtypes=("float32", "uint16"),
                         shape=(None, None), allow_nonfinite=True)
    if depth.shape != (h, w):
        raise InvalidArgumentError.single(
            f"{field}.depth.shape", f"depth is {depth.shape[1]}x{depth.shape[0]}, intrinsics "
            f"say {w}x{h}")
    if depth.dtype == np.uint16:
        depth_m = depth.astype(np.float32) / 1000.0
    else:
        depth_m = depth.astype(np.float32, copy=True)
    depth_m[~np.isfinite(depth_m) | (depth_m <= 0)] = np.nan
    T = pose_to_matrix(msg.camera_to_world, f"{field}.camera_to_world")
    mask = None
    if is_set(msg.instance_mask):
        mask = from_ndarray(msg.instance_mask, f"{field}.instance_mask", dtypes=("uint16",),
                            shape=(h, w))
    K = np.array([[intr.fx, 0, intr.cx], [0, intr.fy, intr.cy], [0, 0, 1]], dtype=np.float64)
    return RgbdView(decode_color(msg.color, f"{field}.color", w, h), depth_m, K, T, mask,
                    msg.camera_id)


def decode_views(views: list[types_pb2.CameraView], field: str = "views") -> list[RgbdView]:
    if not views:
        raise InvalidArgumentError.single(field, "at least one view is required")
    return [decode_view(v, f"{field}[{i}]") for i, v in enumerate(views)]


def decode_workspace(msg: types_pb2.Workspace, field: str) -> tuple[np.ndarray, np.ndarray]:
    """A crop box -> (min_m, max_m), refused unless finite, min < max per axis, and no larger
    than a scene the mapper can take."""
    lo, hi = vec3_to_array(msg.min_m), vec3_to_array(msg.max_m)
    if not (np.isfinite(lo).all() and np.isfinite(hi).all() and (hi > lo).all()):
        raise InvalidArgumentError.single(field, "need finite min_m < max_m per axis")
    check_scene_extent(hi - lo, field)
    return lo, hi
