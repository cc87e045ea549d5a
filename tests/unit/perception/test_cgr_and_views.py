"""Unit tests of the CGR samplers, the scene cache and view decoding (no rendering)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from adavlg.client import camera_view
from adavlg.codecs import InvalidArgumentError
from adavlg.v1 import types_pb2
from services.perception.cache import SceneCache
from services.perception.cgr import (
    CgrOptions,
    merge_cgrs,
    sample_antipodal_cgrs,
    sample_footprint_cgrs,
    sample_instance_cgrs,
)
from services.perception.views import decode_view
from tests.boxes import box_surface


def test_antipodal_cgrs_on_a_box_span_its_faces() -> None:
    size = np.array([0.05, 0.07, 0.10])
    pts, nrm = box_surface(size, spacing_m=0.003)
    cg = sample_antipodal_cgrs(pts, nrm, np.ones(len(pts), np.int32))
    assert len(cg) > 50
    # Every pair spans the box between two opposite faces.
    ok = np.zeros(len(cg), bool)
    for extent in size:
        ok |= np.isclose(cg.widths_m, extent, atol=0.004)
    assert ok.mean() > 0.95
    assert np.abs(np.sum(cg.approaches * cg.baselines, axis=1)).max() < 1e-4
    # Approaches come from above or the side, never from below the table.
    assert (cg.approaches[:, 2] <= 1e-6).all()
    # Balance: pairs through the box's centre line outrank pairs at its ends.
    centre = cg.contact_points_m + 0.5 * cg.widths_m[:, None] * cg.baselines
    best = centre[np.argsort(-cg.probabilities)[:10]]
    worst = centre[np.argsort(cg.probabilities)[:10]]
    mid = np.array([0, 0, 0.05])
    assert np.linalg.norm(best - mid, axis=1).mean() < np.linalg.norm(worst - mid, axis=1).mean()


def test_footprint_cgrs_pinch_a_flat_slab_across_its_narrow_side() -> None:
    g = np.mgrid[-0.1:0.1:0.004, -0.012:0.012:0.004].reshape(2, -1).T
    pts = np.column_stack([g, np.full(len(g), 0.008)])  # a 20 x 2.4 cm slab, seen from above
    cg = sample_footprint_cgrs(pts, np.ones(len(pts), np.int32), table_z_m=0.0)
    narrow = np.abs(cg.baselines[:, 1]) > 0.99
    assert narrow.any() and np.allclose(cg.widths_m[narrow], 0.02, atol=0.005)
    assert np.allclose(cg.approaches, [0, 0, -1])
    merged = merge_cgrs([cg, cg], max_cgrs=5)
    assert len(merged) == 5 and np.all(np.diff(merged.probabilities) <= 0)


def test_one_instance_gets_every_seed_of_its_own_sampling() -> None:
    """Five boxes share the scene's seeds; sampled alone, one box gets them all, and its
    neighbours only count against clearance."""
    pts, nrm, ids = [], [], []
    for k in range(5):
        p, n = box_surface(np.array([0.05, 0.05, 0.08]), spacing_m=0.004)
        pts.append(p + np.array([0.12 * k, 0.0, 0.0]))
        nrm.append(n)
        ids.append(np.full(len(p), k + 1, np.int32))
    points, normals, instance_ids = np.concatenate(pts), np.concatenate(nrm), np.concatenate(ids)
    opts = CgrOptions(max_seeds=400, max_cgrs=400)
    scene = sample_antipodal_cgrs(points, normals, instance_ids, options=opts)
    own = sample_instance_cgrs(points, normals, instance_ids, 3, None, 0.0, opts)
    assert (own.instance_ids == 3).all() and (instance_ids[own.point_indices[
        own.point_indices >= 0]] == 3).all()
    assert len(own) > 2 * (scene.instance_ids == 3).sum()
    centre = own.contact_points_m + 0.5 * own.widths_m[:, None] * own.baselines
    assert np.abs(centre[:, 0] - 0.24).max() < 0.03  # pairs across box 3, not to a neighbour


def test_scene_cache_is_bounded_and_expires() -> None:
    cache: SceneCache[int] = SceneCache(max_entries=2, ttl_s=0.2)
    a, b = cache.put(1), cache.put(2)
    assert cache.get(a) == 1
    c = cache.put(3)  # evicts the least recently used: b
    assert cache.get(b) is None and cache.get(a) == 1 and cache.get(c) == 3
    time.sleep(0.25)
    assert cache.get(a) is None and len(cache) == 0


def _view() -> types_pb2.CameraView:
    K = np.array([[300.0, 0, 160], [0, 300.0, 120], [0, 0, 1]])
    return camera_view(np.full((240, 320), 0.5, np.float32), K, np.eye(4),
                       rgb=np.zeros((240, 320, 3), np.uint8))


def test_view_decoding_names_bad_fields() -> None:
    v = decode_view(_view(), "views[0]")
    assert v.depth_m.shape == (240, 320) and np.allclose(v.K[0, 0], 300)
    bad = _view()
    bad.intrinsics.width = 300
    with pytest.raises(InvalidArgumentError) as err:
        decode_view(bad, "views[1]")
    assert err.value.violations[0].field == "views[1].depth.shape"
    bad = _view()
    bad.camera_to_world.orientation.w = 2.0
    with pytest.raises(InvalidArgumentError) as err:
        decode_view(bad, "views[0]")
    assert err.value.violations[0].field == "views[0].camera_to_world.orientation"
    bad = _view()
    bad.color.encoded = b"not an image"
    with pytest.raises(InvalidArgumentError) as err:
        decode_view(bad, "views[0]")
    assert err.value.violations[0].field == "views[0].color.encoded"
    mm = _view()
    mm.depth.CopyFrom(camera_view(np.zeros((240, 320), np.float32), np.eye(3), np.eye(4)).depth)
    mm.depth.dtype = types_pb2.DATA_TYPE_UINT16
    mm.depth.data = (np.full((240, 320), 750, np.uint16)).tobytes()
    assert np.allclose(decode_view(mm, "v").depth_m, 0.75)
