"""Perceive on awkward but valid input (mixed resolutions, tiny images, large mask ids) and on
hostile input (decompression bombs): answers or field errors, never a crash."""

from __future__ import annotations

import io
import struct
import tracemalloc
import zlib

import numpy as np
import pytest
import torch
from PIL import Image

from adavlg.client import camera_view
from adavlg.codecs import InvalidArgumentError, from_ndarray
from adavlg.v1 import perception_pb2 as pb
from adavlg.v1 import types_pb2
from services.perception.features import ViewStack, feature_field
from services.perception.fusion import backproject
from services.perception.instances import lift_masks
from services.perception.server import PerceptionServicer
from services.perception.views import RgbdView

CAM_Z_M = 0.6
# OpenCV camera looking straight down from CAM_Z_M (x right, y down, z forward = world -z).
TOP_DOWN = np.array([[1.0, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, CAM_Z_M], [0, 0, 0, 1]])


def _intrinsics(w: int, h: int, f: float) -> np.ndarray:
    return np.array([[f, 0, w / 2], [0, f, h / 2], [0, 0, 1]])


def _depth(w: int, h: int) -> np.ndarray:
    """Table at world z = 0 with a 5 cm box in the middle third."""
    d = np.full((h, w), CAM_Z_M, np.float32)
    d[h // 3:2 * h // 3, w // 3:2 * w // 3] = CAM_Z_M - 0.05
    return d


def _view(w: int, h: int, f: float | None = None) -> types_pb2.CameraView:
    # f proportional to the size: every resolution sees the same patch of table.
    return camera_view(_depth(w, h), _intrinsics(w, h, f or 0.9 * max(w, h)), TOP_DOWN,
                       rgb=np.full((h, w, 3), 100, np.uint8))


@pytest.fixture(scope="module")
def servicer(backbone) -> PerceptionServicer:
    s = PerceptionServicer()
    s.backbone = backbone  # what load() sets, without the warm-up
    return s


def test_views_of_different_resolutions_fuse_and_get_descriptors(servicer) -> None:
    resp = servicer._run(pb.PerceiveRequest(views=[_view(64, 48), _view(128, 96)]))
    points = from_ndarray(resp.points_m, "points_m")
    desc = from_ndarray(resp.descriptors, "descriptors")
    assert len(points) > 100 and desc.shape == (len(points), 32)
    assert np.isfinite(desc).all() and (np.linalg.norm(desc, axis=1) > 0.5).mean() > 0.9


def test_feature_field_over_mixed_resolutions_equals_the_per_view_fields() -> None:
    sizes = [(64, 48, 60.0, 0.0), (96, 80, 90.0, 0.05)]  # w, h, f, camera x offset
    Ks, Ts, depths, feats = [], [], [], []
    g = torch.Generator().manual_seed(0)
    for w, h, f, dx in sizes:
        T = TOP_DOWN.copy()
        T[0, 3] = dx
        Ks.append(_intrinsics(w, h, f))
        Ts.append(T)
        depths.append(np.full((h, w), CAM_Z_M, np.float32))
        feats.append(torch.randn(8, h // 8, w // 8, generator=g))
    xs = np.linspace(-0.3, 0.35, 40)
    pts = torch.tensor([[x, y, 0.0] for x in xs for y in xs[::2]], dtype=torch.float32)
    mixed, total = feature_field(pts, ViewStack.from_views(feats, depths, Ks, Ts))
    parts = [feature_field(pts, ViewStack.from_views([f], [d], [K], [T]))
             for f, d, K, T in zip(feats, depths, Ks, Ts, strict=True)]
    weights = torch.stack([w for _, w in parts])
    expected = sum(f * w[:, None] for f, w in parts) / weights.sum(0).clamp(min=1e-6)[:, None]
    both = (weights > 0).all(0)
    assert both.sum() > 50 and ((weights > 0).sum(0) == 1).sum() > 50  # overlap and not
    assert torch.allclose(total, weights.sum(0), atol=1e-5)
    assert torch.allclose(mixed, expected, atol=1e-5)


@pytest.mark.parametrize("w,h", [(4, 4), (8, 8), (1, 64), (64, 1), (2, 200), (200, 2)])
def test_tiny_images_get_descriptors_instead_of_crashing(servicer, w: int, h: int) -> None:
    resp = servicer._run(pb.PerceiveRequest(views=[_view(w, h)]))
    points = from_ndarray(resp.points_m, "points_m")
    desc = from_ndarray(resp.descriptors, "descriptors")
    assert len(points) >= 10 and desc.shape == (len(points), 32) and np.isfinite(desc).all()


def _png_declaring(w: int, h: int) -> bytes:
    """A ~70-byte PNG whose header claims w x h (a decompression bomb, cheap to build)."""
    buf = io.BytesIO()
    Image.new("1", (1, 1)).save(buf, "PNG")
    data = bytearray(buf.getvalue())
    data[16:24] = struct.pack(">II", w, h)  # IHDR width, height
    data[29:33] = struct.pack(">I", zlib.crc32(bytes(data[12:29])))
    return bytes(data)


@pytest.mark.parametrize("w,h", [(15000, 15000), (10000, 10000), (9000, 9000), (65, 48)])
def test_encoded_colour_is_refused_by_its_header_size(servicer, w: int, h: int) -> None:
    view = _view(64, 48)
    view.color.encoded = _png_declaring(w, h)
    with pytest.raises(InvalidArgumentError) as err:
        servicer._run(pb.PerceiveRequest(views=[_view(64, 48), view]))
    assert err.value.violations[0].field == "views[1].color.encoded"
    assert "64x48" in err.value.violations[0].description


def _mask_scene(w: int = 16, h: int = 12) -> tuple[np.ndarray, RgbdView]:
    depth = _depth(w, h)
    view = RgbdView(np.zeros((h, w, 3), np.uint8), depth, _intrinsics(w, h, 0.9 * w), TOP_DOWN)
    points, _ = backproject(depth, view.K, view.T_world_camera)
    return points.astype(np.float64), view


def _dense_votes(points: np.ndarray, views: list[RgbdView]) -> np.ndarray:
    """The original [N, max_id + 1] vote table, as the reference for small ids."""
    votes = np.zeros((len(points), 1 + max(int(v.instance_mask.max()) for v in views)), int)
    for v in views:
        T_cw = np.linalg.inv(v.T_world_camera)
        cam = points @ T_cw[:3, :3].T + T_cw[:3, 3]
        u = np.round(v.K[0, 0] * cam[:, 0] / cam[:, 2] + v.K[0, 2]).astype(int)
        r = np.round(v.K[1, 1] * cam[:, 1] / cam[:, 2] + v.K[1, 2]).astype(int)
        ok = (u >= 0) & (u < v.shape[1]) & (r >= 0) & (r < v.shape[0])
        ok[ok] &= np.abs(v.depth_m[r[ok], u[ok]] - cam[ok, 2]) < 0.01
        np.add.at(votes, (np.flatnonzero(ok), v.instance_mask[r[ok], u[ok]]), 1)
    return votes.argmax(axis=1)


def test_mask_votes_match_the_dense_table_with_ties_to_the_smaller_id() -> None:
    points, view = _mask_scene()
    rng = np.random.default_rng(0)
    views = [RgbdView(view.rgb, view.depth_m, view.K, view.T_world_camera,
                      rng.integers(0, 4, view.shape).astype(np.uint16)) for _ in range(4)]
    np.testing.assert_array_equal(lift_masks(points, views), _dense_votes(points, views))


def test_a_large_mask_id_costs_memory_per_label_not_per_id_value() -> None:
    points, view = _mask_scene()
    mask = np.zeros(view.shape, np.uint16)
    mask[4:8, 5:10] = 65535  # the box; an N x 65536 vote table would be ~50 MB here
    view.instance_mask = mask
    tracemalloc.start()
    try:
        ids = lift_masks(points, [view])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 2_000_000, peak
    small = RgbdView(view.rgb, view.depth_m, view.K, view.T_world_camera,
                     np.where(mask > 0, 3, 0).astype(np.uint16))
    np.testing.assert_array_equal(ids, np.where(lift_masks(points, [small]) == 3, 65535, 0))
    assert (ids == 65535).sum() > 0


@pytest.mark.parametrize("half_width_m, refused", [(0.99, False), (1.5, True), (1e300, True)])
def test_a_workspace_wider_than_the_mappers_scene_bound_is_refused_as_workspace(
        half_width_m: float, refused: bool) -> None:
    from adavlg.codecs import vec3
    from services.perception.server import decode_options

    req = pb.PerceiveRequest()
    req.workspace.min_m.CopyFrom(vec3([-half_width_m, -half_width_m, -0.02]))
    req.workspace.max_m.CopyFrom(vec3([half_width_m, half_width_m, 0.4]))
    if not refused:
        lo, hi = decode_options(req).workspace
        assert hi[0] - lo[0] == pytest.approx(2 * half_width_m)
        return
    with pytest.raises(InvalidArgumentError, match=r"must be <= 2\.0 m") as err:
        decode_options(req)
    assert err.value.violations[0].field == "workspace"


def test_perceive_stops_between_stages_when_asked() -> None:
    from services.perception.core import PerceptionCancelledError, perceive
    from services.perception.views import decode_views

    views = decode_views([_view(64, 48)])
    asked: list[int] = []

    def stop_after_first() -> bool:
        asked.append(1)
        return True

    with pytest.raises(PerceptionCancelledError, match="after fusion"):
        perceive(views, None, should_stop=stop_after_first)
    assert len(asked) == 1
    never = perceive(views, None, should_stop=lambda: False)
    plain = perceive(views, None)
    np.testing.assert_array_equal(never.cloud.points_m, plain.cloud.points_m)


def test_a_cancelled_perceive_stops_its_worker_before_letting_the_next_one_in() -> None:
    import asyncio
    import threading
    import time

    servicer = PerceptionServicer()
    events: list[str] = []
    started = threading.Event()

    def slow_run(request: pb.PerceiveRequest, should_stop: object = None) -> pb.PerceiveResponse:
        started.set()
        while not should_stop():  # type: ignore[operator]
            time.sleep(0.005)
        events.append("worker stopped")
        return pb.PerceiveResponse()

    servicer._run = slow_run  # type: ignore[method-assign]

    async def main() -> None:
        call = asyncio.ensure_future(servicer.Perceive(pb.PerceiveRequest(), None))  # type: ignore[arg-type]
        while not started.is_set():
            await asyncio.sleep(0.005)
        call.cancel()
        with pytest.raises(asyncio.CancelledError):
            await call
        events.append("cancel done")
        assert not servicer._lock.locked()

    asyncio.run(main())
    assert events == ["worker stopped", "cancel done"]
