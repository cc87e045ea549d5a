"""Camera rig and rendering: RGB, metric depth, object/part segmentation, OpenCV calibration.

Conventions published with every image (the same ones `CameraView` carries on the wire):
- `Intrinsics(fx, fy, cx, cy, width, height)` in pixels, OpenCV style: pixel (u, v) = (column,
  row) has its centre at integer coordinates, so a camera-frame point (x, y, z) projects to
  u = fx x / z + cx, v = fy y / z + cy.
- `T_world_camera` (camera_to_world), 4x4, OpenCV camera axes: x right, y down, z forward.
- `depth_m` is metric z along the optical axis (not ray length), float32, 0 where invalid.

Rendering uses PyBullet's CPU `ER_TINY_RENDERER` (no GPU on these machines).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pybullet as p

from sim_harness.transforms import transform_points

# OpenCV camera axes (x right, y down, z forward) vs OpenGL's (x right, y up, z backward).
_CV_FROM_GL = np.diag([1.0, -1.0, -1.0, 1.0])
_LINK_SHIFT = 24  # PyBullet packs OBJECT_AND_LINKINDEX as uid + ((link + 1) << 24)


@dataclass(frozen=True)
class Intrinsics:
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @classmethod
    def from_fov(cls, width: int, height: int, fov_y_deg: float) -> Intrinsics:
        """Square pixels, vertical field of view `fov_y_deg`, symmetric frustum (as PyBullet's
        `computeProjectionMatrixFOV`), with the principal point where TinyRenderer puts it.

        TinyRenderer samples column u at NDC x = 2u/W − 1 and row v at NDC y = 1 − 2(v + 1)/H
        (integer raster positions, then a row flip), so the optical axis hits (W/2, H/2 − 1) in
        OpenCV pixel coordinates — measured, see tests/unit/sim/test_cameras.py.
        """
        fy = 0.5 * height / np.tan(0.5 * np.deg2rad(fov_y_deg))
        return cls(fx=fy, fy=fy, cx=0.5 * width, cy=0.5 * height - 1.0, width=width, height=height)

    def to_dict(self) -> dict[str, Any]:
        return {
            "fx": self.fx,
            "fy": self.fy,
            "cx": self.cx,
            "cy": self.cy,
            "width": self.width,
            "height": self.height,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Intrinsics:
        return cls(
            fx=float(data["fx"]),
            fy=float(data["fy"]),
            cx=float(data["cx"]),
            cy=float(data["cy"]),
            width=int(data["width"]),
            height=int(data["height"]),
        )


@dataclass(frozen=True)
class Camera:
    name: str
    intrinsics: Intrinsics
    T_world_camera: np.ndarray = field(repr=False)  # OpenCV axes
    near_m: float = 0.05
    far_m: float = 3.0

    def view_matrix_gl(self) -> list[float]:
        """PyBullet's view matrix: world → OpenGL camera, column-major."""
        view = np.linalg.inv(self.T_world_camera @ _CV_FROM_GL)
        return view.flatten(order="F").tolist()

    def projection_matrix_gl(self) -> list[float]:
        """OpenGL projection reproducing `intrinsics` under TinyRenderer's raster convention."""
        k, n, f = self.intrinsics, self.near_m, self.far_m
        w, h = k.width, k.height
        cy_raster = k.cy + 1.0  # rows are sampled one pixel below NDC (see Intrinsics.from_fov)
        proj = np.array(
            [
                [2 * k.fx / w, 0.0, 1 - 2 * k.cx / w, 0.0],
                [0.0, 2 * k.fy / h, 2 * cy_raster / h - 1, 0.0],
                [0.0, 0.0, -(f + n) / (f - n), -2 * f * n / (f - n)],
                [0.0, 0.0, -1.0, 0.0],
            ]
        )
        return proj.flatten(order="F").tolist()

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "intrinsics": self.intrinsics.to_dict(),
            "T_world_camera": np.asarray(self.T_world_camera).tolist(),
            "near_m": self.near_m,
            "far_m": self.far_m,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Camera:
        return cls(
            name=data["name"],
            intrinsics=Intrinsics.from_dict(data["intrinsics"]),
            T_world_camera=np.array(data["T_world_camera"], dtype=np.float64),
            near_m=float(data["near_m"]),
            far_m=float(data["far_m"]),
        )


@dataclass(frozen=True)
class RigSpec:
    """Default rig (DESIGN §6): four cameras around the table at 45° elevation plus a top-down.

    Distances are from `target_m` (the workspace centre, relative to the table-top centre).
    """

    n_around: int = 4
    elevation_deg: float = 45.0
    azimuth_offset_deg: float = 45.0
    distance_m: float = 0.75
    top_down: bool = True
    top_distance_m: float = 0.75
    width: int = 320
    height: int = 240
    fov_y_deg: float = 60.0
    target_m: tuple[float, float, float] = (0.0, 0.0, 0.05)
    near_m: float = 0.05
    far_m: float = 3.0


def look_at(
    eye_m: np.ndarray, target_m: np.ndarray, up_hint: np.ndarray | None = None
) -> np.ndarray:
    """T_world_camera (OpenCV axes) for a camera at `eye_m` whose z axis points at `target_m`.

    Image "up" (−y) follows `up_hint` (world +z by default, world +x when looking straight down).
    """
    eye, target = np.asarray(eye_m, dtype=np.float64), np.asarray(target_m, dtype=np.float64)
    z = target - eye
    z /= np.linalg.norm(z)
    up = np.array([0.0, 0.0, 1.0]) if up_hint is None else np.asarray(up_hint, dtype=np.float64)
    if abs(float(np.dot(up, z))) > 0.999:
        up = np.array([1.0, 0.0, 0.0])
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


def picture_camera(camera: Camera, scale: float = 2.0) -> Camera:
    """The same camera with ``scale`` times the pixels (same pose and field of view), for
    pictures people look at; what the stack is sent stays the rig's resolution."""
    k = camera.intrinsics
    fov_y_deg = float(np.rad2deg(2 * np.arctan(0.5 * k.height / k.fy)))
    return replace(camera, name=f"{camera.name}@x{scale:g}", intrinsics=Intrinsics.from_fov(
        round(k.width * scale), round(k.height * scale), fov_y_deg))


def closeup_camera(target_m: np.ndarray, toward_m: np.ndarray, distance_m: float = 0.35,
                   elevation_deg: float = 35.0, width: int = 480, height: int = 360,
                   fov_y_deg: float = 45.0) -> Camera:
    """A camera ``distance_m`` from ``target_m`` (a grasp's contact), on the side of
    ``toward_m`` (e.g. an overview camera's eye) at ``elevation_deg`` above the horizontal."""
    target = np.asarray(target_m, dtype=np.float64)
    side = np.asarray(toward_m, dtype=np.float64)[:2] - target[:2]
    side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-9 else np.array([1.0, 0.0])
    el = np.deg2rad(elevation_deg)
    eye = target + distance_m * np.array([side[0] * np.cos(el), side[1] * np.cos(el),
                                          np.sin(el)])
    return Camera("closeup", Intrinsics.from_fov(width, height, fov_y_deg),
                  look_at(eye, target), near_m=0.02, far_m=3.0)


def make_rig(spec: RigSpec = RigSpec(), table_top_z_m: float = 0.0) -> list[Camera]:
    target = np.array(spec.target_m, dtype=np.float64) + np.array([0.0, 0.0, table_top_z_m])
    intrinsics = Intrinsics.from_fov(spec.width, spec.height, spec.fov_y_deg)
    elevation = np.deg2rad(spec.elevation_deg)
    cameras = []
    for i in range(spec.n_around):
        azimuth = np.deg2rad(spec.azimuth_offset_deg + 360.0 * i / spec.n_around)
        direction = np.array(
            [
                np.cos(elevation) * np.cos(azimuth),
                np.cos(elevation) * np.sin(azimuth),
                np.sin(elevation),
            ]
        )
        cameras.append(
            Camera(
                f"around_{i}",
                intrinsics,
                look_at(target + spec.distance_m * direction, target),
                spec.near_m,
                spec.far_m,
            )
        )
    if spec.top_down:
        eye = target + np.array([0.0, 0.0, spec.top_distance_m])
        cameras.append(Camera("top", intrinsics, look_at(eye, target), spec.near_m, spec.far_m))
    return cameras


@dataclass(frozen=True)
class DepthNoise:
    """Multiplicative Gaussian noise on depth plus random dropout to 0 (invalid)."""

    relative_sigma: float = 0.002
    dropout_probability: float = 0.01


def apply_depth_noise(
    depth_m: np.ndarray, noise: DepthNoise, rng: np.random.Generator
) -> np.ndarray:
    noisy = depth_m * (1.0 + noise.relative_sigma * rng.standard_normal(depth_m.shape))
    noisy[rng.random(depth_m.shape) < noise.dropout_probability] = 0.0
    noisy[depth_m <= 0] = 0.0
    return noisy.astype(np.float32)


@dataclass(frozen=True)
class Frame:
    """One rendered view; `World.part_labels(frame)` turns (body, link) into part indices."""

    camera: Camera
    rgb: np.ndarray  # [H, W, 3] uint8
    depth_m: np.ndarray  # [H, W] float32, 0 = invalid (no surface within far_m)
    body_id: np.ndarray  # [H, W] int32 PyBullet body unique id, -1 = background
    link_index: np.ndarray  # [H, W] int32, -1 = base link (and background)


def decode_segmentation(seg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """PyBullet OBJECT_AND_LINKINDEX mask → (body id, link index); background → (-1, -1)."""
    seg = np.asarray(seg, dtype=np.int64)
    background = seg < 0
    body = np.where(background, -1, seg & ((1 << _LINK_SHIFT) - 1)).astype(np.int32)
    link = np.where(background, -1, (seg >> _LINK_SHIFT) - 1).astype(np.int32)
    return body, link


def zbuffer_to_depth_m(zbuffer: np.ndarray, near_m: float, far_m: float) -> np.ndarray:
    """OpenGL's non-linear [0, 1] depth buffer → metric z; far-plane pixels (no hit) → 0."""
    z = np.asarray(zbuffer, dtype=np.float64)
    depth = far_m * near_m / (far_m - (far_m - near_m) * z)
    depth[z >= 1.0 - 1e-7] = 0.0
    return depth.astype(np.float32)


def render(
    client_id: int,
    camera: Camera,
    *,
    noise: DepthNoise | None = None,
    rng: np.random.Generator | None = None,
    light_direction: tuple[float, float, float] = (0.4, -0.3, 1.0),
) -> Frame:
    k = camera.intrinsics
    _, _, rgba, zbuffer, seg = p.getCameraImage(
        k.width,
        k.height,
        camera.view_matrix_gl(),
        camera.projection_matrix_gl(),
        lightDirection=list(light_direction),
        shadow=0,
        renderer=p.ER_TINY_RENDERER,
        flags=p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX,
        physicsClientId=client_id,
    )
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(k.height, k.width, 4)[..., :3]
    depth = zbuffer_to_depth_m(
        np.asarray(zbuffer).reshape(k.height, k.width), camera.near_m, camera.far_m
    )
    if noise is not None:
        if rng is None:
            raise ValueError("depth noise needs a seeded rng")
        depth = apply_depth_noise(depth, noise, rng)
    body, link = decode_segmentation(np.asarray(seg).reshape(k.height, k.width))
    return Frame(camera, np.ascontiguousarray(rgb), depth, body, link)


def backproject(
    depth_m: np.ndarray,
    intrinsics: Intrinsics,
    T_world_camera: np.ndarray,
    mask: np.ndarray | None = None,
) -> np.ndarray:
    """World points [N, 3] of the pixels with depth > 0 (and `mask`), in row-major pixel order.

    So `labels[valid]` lines up with the result for any per-pixel array `labels`, where
    `valid = (depth_m > 0) & mask`.
    """
    valid = depth_m > 0 if mask is None else (depth_m > 0) & mask
    v, u = np.nonzero(valid)
    z = depth_m[v, u].astype(np.float64)
    points_camera = np.stack(
        [(u - intrinsics.cx) * z / intrinsics.fx, (v - intrinsics.cy) * z / intrinsics.fy, z],
        axis=1,
    )
    return transform_points(np.asarray(T_world_camera, dtype=np.float64), points_camera)
