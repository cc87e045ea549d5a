"""Multipart uploads of ``POST /v1/grasps``: a JSON ``request`` part plus per-view files.

Files: ``color_{i}`` (PNG/JPEG), ``depth_{i}`` (``.npy`` float32 metres or uint16 millimetres,
or a 16-bit PNG in millimetres), ``mask_{i}`` (``.npy`` or 16-bit PNG, uint16 ids), or one
``arrays`` ``.npz`` holding ``depth_{i}``, ``rgb_{i}`` and ``mask_{i}``. Arrays are loaded with
``allow_pickle=False``. Every part and entry must name a view of the request, and each view
field comes from one source (JSON, file or ``arrays``): nothing sent is dropped or overwritten.
"""

from __future__ import annotations

import io
import json
import re
import zipfile
from collections import Counter

import numpy as np
from PIL import Image, UnidentifiedImageError
from pydantic import ValidationError
from starlette.datastructures import FormData, UploadFile

from adavlg.codecs import FieldViolation, InvalidArgumentError, is_set, to_ndarray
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
    except Image.DecompressionBombError as exc:  # a few kB of PNG can claim 10^10 pixels
        raise InvalidArgumentError.single(field, f"image too large: {exc}") from exc
    except (UnidentifiedImageError, OSError) as exc:
        raise InvalidArgumentError.single(field, "neither a .npy array nor an image") from exc


def _integers(arr: np.ndarray, field: str, dtype: type[np.integer], what: str) -> np.ndarray:
    """``arr`` as ``dtype`` when every value is an integer in its range: a cast alone would
    wrap 66,136 mm to 600 mm, or -1 to instance 65,535."""
    info = np.iinfo(dtype)
    if arr.dtype.kind not in "uib" or (arr.size and (arr.min() < info.min or arr.max() > info.max)):
        found = arr.dtype if arr.dtype.kind not in "uib" else f"values {arr.min()}..{arr.max()}"
        raise InvalidArgumentError.single(field, f"{what} must be integers in "
                                                 f"{info.min}..{info.max}, got {found}")
    return arr.astype(dtype)


def _depth_array(arr: np.ndarray, field: str) -> np.ndarray:
    if arr.dtype in (np.float32, np.float64):
        return arr.astype(np.float32)
    if arr.dtype.kind in "ui":  # 16-bit PNGs decode as I;16 or I
        return _integers(arr, field, np.uint16, "depth in millimetres")
    raise InvalidArgumentError.single(field, f"depth must be float32 metres or uint16 mm, "
                                             f"got {arr.dtype}")


_PART = re.compile(r"(color|depth|mask)_(\d+)")
_ARRAY = re.compile(r"(rgb|depth|mask)_(\d+)")


def check_parts(names: list[str], files: set[str], array_names: list[str], n_views: int,
                ) -> list[FieldViolation]:
    """Every part and ``arrays`` entry must land in a view: one left over would be lost."""
    out = []
    for name, count in sorted(Counter(names).items()):
        if count > 1:
            out.append(FieldViolation(name, f"sent {count} times; send it once"))
        m = _PART.fullmatch(name)
        if name == "request":
            continue
        if name != "arrays" and not m:
            out.append(FieldViolation(name, "unknown part; expected request, arrays, color_{i}, "
                                            "depth_{i} or mask_{i}"))
        elif m and int(m[2]) >= n_views:
            out.append(FieldViolation(name, f"no view {m[2]}: the request has {n_views} "
                                            "view(s)"))
        elif name not in files:
            out.append(FieldViolation(name, "must be a file part"))
    for key in array_names:
        m = _ARRAY.fullmatch(key)
        if not m or int(m[2]) >= n_views:
            out.append(FieldViolation(
                "arrays", f"entry '{key}' matches no view (the request has {n_views}); "
                "expected depth_{i}, rgb_{i} or mask_{i}"))
    return out


async def request_from_form(form: FormData,
                            ) -> tuple[grasp_pb2.PlanGraspRequest, dict[str, str]]:
    """The request, and which part each uploaded view field came from (``views[0].depth``
    -> ``depth_0``), so that errors found downstream name what the client sent."""
    raw = form.get("request")
    if raw is None:
        raise InvalidArgumentError.single("request", "multipart needs a JSON part 'request'")
    try:
        text = (await raw.read()).decode() if isinstance(raw, UploadFile) else str(raw)
    except UnicodeDecodeError as exc:
        raise InvalidArgumentError.single("request", f"not UTF-8 text: {exc}") from exc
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
            loaded = np.load(io.BytesIO(await npz.read()), allow_pickle=False)
        except (ValueError, zipfile.BadZipFile, OSError) as exc:
            raise InvalidArgumentError.single("arrays", f"unreadable .npz: {exc}") from exc
        if not isinstance(loaded, np.lib.npyio.NpzFile):  # a lone .npy: no names to go by
            raise InvalidArgumentError.single(
                "arrays", "an .npz archive of named arrays (depth_0, rgb_0, mask_0, ...), "
                "not a single .npy array")
        try:
            with loaded as z:
                arrays = {k: z[k] for k in z.files}
        except (ValueError, zipfile.BadZipFile, OSError) as exc:
            raise InvalidArgumentError.single("arrays", f"unreadable .npz: {exc}") from exc
    names = [k for k, _ in form.multi_items()]
    files = {k for k, v in form.multi_items() if isinstance(v, UploadFile)}
    violations = check_parts(names, files, list(arrays), len(req.views))
    for i, view in enumerate(req.views):
        # One source per view field: a second one would silently replace the first.
        for part, entry, proto_field, in_json in (
                (f"color_{i}", f"rgb_{i}", "color", view.HasField("color")),
                (f"depth_{i}", f"depth_{i}", "depth", is_set(view.depth)),
                (f"mask_{i}", f"mask_{i}", "instance_mask", is_set(view.instance_mask))):
            sources = [s for s, given in ((f"file {part}", part in files),
                                          (f"arrays entry {entry}", entry in arrays),
                                          (f"views[{i}].{proto_field} in the request part",
                                           in_json)) if given]
            if len(sources) > 1:
                given_as = " and ".join(sources)
                violations.append(FieldViolation(part, f"ambiguous: given as {given_as}; "
                                                       "send one"))
    if violations:
        raise InvalidArgumentError(violations)
    renames: dict[str, str] = {}
    for i, view in enumerate(req.views):
        color, depth, mask = (form.get(f"{k}_{i}") for k in ("color", "depth", "mask"))
        if isinstance(color, UploadFile):
            view.color.encoded = await color.read()
            renames[f"views[{i}].color"] = f"color_{i}"
        elif f"rgb_{i}" in arrays:
            view.color.rgb.CopyFrom(to_ndarray(
                _integers(arrays[f"rgb_{i}"], f"rgb_{i}", np.uint8, "colour")))
            renames[f"views[{i}].color"] = f"rgb_{i}"
        if isinstance(depth, UploadFile):
            d = _load_array(await depth.read(), f"depth_{i}")
            view.depth.CopyFrom(to_ndarray(_depth_array(d, f"depth_{i}")))
            renames[f"views[{i}].depth"] = f"depth_{i}"
        elif f"depth_{i}" in arrays:
            view.depth.CopyFrom(to_ndarray(_depth_array(arrays[f"depth_{i}"], f"depth_{i}")))
            renames[f"views[{i}].depth"] = f"depth_{i}"
        m = (_load_array(await mask.read(), f"mask_{i}") if isinstance(mask, UploadFile)
             else arrays.get(f"mask_{i}"))
        if m is not None:
            view.instance_mask.CopyFrom(to_ndarray(
                _integers(m, f"mask_{i}", np.uint16, "instance ids")))
            renames[f"views[{i}].instance_mask"] = f"mask_{i}"
    return req, renames
