"""Multipart uploads of ``POST /v1/grasps``: a JSON ``request`` part plus per-view files.

Files: ``color_{i}`` (PNG/JPEG), ``depth_{i}`` (``.npy`` float32 metres or uint16 millimetres,
or a 16-bit PNG in millimetres), ``mask_{i}`` (``.npy`` or 16-bit PNG, uint16 ids), or one
``arrays`` ``.npz`` holding ``depth_{i}``, ``rgb_{i}`` and ``mask_{i}``. Arrays are loaded with
``allow_pickle=False``.
"""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
from PIL import Image, UnidentifiedImageError
from pydantic import ValidationError
from starlette.datastructures import FormData, UploadFile

from adavlg.codecs import InvalidArgumentError, to_ndarray
from adavlg.v1 import grasp_pb2
from services.gateway.schemas import PlanGraspIn


def _load_array(data: bytes, field: str) -> np.ndarray:
    if data[:6] == b"\x93NUMPY":
        try:
            return np.load(io.BytesIO(data), allow_pickle=False)
        except ValueError as exc:
            raise InvalidArgumentError.single(field, f"unreadable .npy: {exc}") from exc
    try:
        return np.asarray(Image.open(io.BytesIO(data)))
    except (UnidentifiedImageError, OSError) as exc:
        raise InvalidArgumentError.single(field, "neither a .npy array nor an image") from exc


def _depth_array(arr: np.ndarray, field: str) -> np.ndarray:
    if arr.dtype in (np.float32, np.float64):
        return arr.astype(np.float32)
    if arr.dtype in (np.uint16, np.int32, np.uint32):  # 16-bit PNGs decode as I;16 or I
        return arr.astype(np.uint16)
    raise InvalidArgumentError.single(field, f"depth must be float32 metres or uint16 mm, "
                                             f"got {arr.dtype}")


async def request_from_form(form: FormData) -> grasp_pb2.PlanGraspRequest:
    raw = form.get("request")
    if raw is None:
        raise InvalidArgumentError.single("request", "multipart needs a JSON part 'request'")
    text = (await raw.read()).decode() if isinstance(raw, UploadFile) else str(raw)
    try:
        body = PlanGraspIn.model_validate(json.loads(text))
    except json.JSONDecodeError as exc:
        raise InvalidArgumentError.single("request", f"not JSON: {exc}") from exc
    except ValidationError as exc:
        raise InvalidArgumentError.single(
            "request", "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}"
                                 for e in exc.errors())) from exc
    req = body.to_proto()
    arrays: dict[str, np.ndarray] = {}
    npz = form.get("arrays")
    if isinstance(npz, UploadFile):
        try:
            with np.load(io.BytesIO(await npz.read()), allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
        except (ValueError, zipfile.BadZipFile, OSError) as exc:
            raise InvalidArgumentError.single("arrays", f"unreadable .npz: {exc}") from exc
    for i, view in enumerate(req.views):
        color, depth, mask = (form.get(f"{k}_{i}") for k in ("color", "depth", "mask"))
        if isinstance(color, UploadFile):
            view.color.encoded = await color.read()
        elif f"rgb_{i}" in arrays:
            view.color.rgb.CopyFrom(to_ndarray(arrays[f"rgb_{i}"].astype(np.uint8)))
        if isinstance(depth, UploadFile):
            d = _load_array(await depth.read(), f"depth_{i}")
            view.depth.CopyFrom(to_ndarray(_depth_array(d, f"depth_{i}")))
        elif f"depth_{i}" in arrays:
            view.depth.CopyFrom(to_ndarray(_depth_array(arrays[f"depth_{i}"], f"depth_{i}")))
        m = (_load_array(await mask.read(), f"mask_{i}") if isinstance(mask, UploadFile)
             else arrays.get(f"mask_{i}"))
        if m is not None:
            view.instance_mask.CopyFrom(to_ndarray(m.astype(np.uint16)))
    return req
