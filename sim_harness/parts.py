"""Procedural functional objects as NAMED PARTS, each part a list of convex pieces.

Every piece is a closed convex hull, so one piece = one PyBullet convex collision shape and the
part's visual mesh is the concatenation of its pieces: what is rendered is exactly what collides,
and every vertex carries the part it belongs to. Hollow shapes (mug, cup, bowl, pan walls) are
shells of revolution cut into annular sectors; the hull of a sector only adds the sliver between
the inner arc and its chord (< 1 mm at 16 sectors), which keeps cavities open for fingers.

Geometry frame: z up, object standing upright on z = 0, centred on the z axis; metres.
Dimensions are sampled from the caller's generator within realistic ranges; at least one
graspable dimension (a body diameter, a handle, a rim) fits a 0–12 cm hand aperture.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import trimesh

# Effective densities (kg/m³): solid hulls stand in for filled or hollow objects, so e.g. a
# bottle's body density is its filled mass over its envelope volume.
CERAMIC, PLASTIC, STEEL, ALUMINIUM, WOOD = 2400.0, 1000.0, 7800.0, 2700.0, 700.0


@dataclass
class Part:
    name: str
    pieces: list[trimesh.Trimesh]
    density_kg_m3: float
    rgba: tuple[float, float, float, float]


def hull(points_m: np.ndarray) -> trimesh.Trimesh:
    return trimesh.convex.convex_hull(np.asarray(points_m, dtype=np.float64))


def _ring(radius_m: float, z_m: float, angles_rad: np.ndarray) -> np.ndarray:
    return np.stack(
        [
            radius_m * np.cos(angles_rad),
            radius_m * np.sin(angles_rad),
            np.full_like(angles_rad, z_m),
        ],
        axis=1,
    )


def solid_of_revolution(
    radii_m: list[float], heights_m: list[float], n_sides: int = 24
) -> list[trimesh.Trimesh]:
    """A stack of frustums along z, one convex piece per profile segment."""
    angles = np.linspace(0.0, 2 * np.pi, n_sides, endpoint=False)
    pieces = []
    for i in range(len(radii_m) - 1):
        pts = np.concatenate(
            [
                _ring(max(radii_m[i], 1e-4), heights_m[i], angles),
                _ring(max(radii_m[i + 1], 1e-4), heights_m[i + 1], angles),
            ]
        )
        pieces.append(hull(pts))
    return pieces


def shell_of_revolution(
    radii_m: list[float],
    heights_m: list[float],
    thickness_m: float,
    n_sectors: int = 16,
    n_arc: int = 3,
) -> list[trimesh.Trimesh]:
    """A thin wall around the z axis whose mid-surface follows the (r, z) profile.

    Cut into profile bands × angular sectors; the wall is offset ±thickness/2 along the profile
    normal, averaged at interior profile vertices so neighbouring bands share their faces.
    """
    r = np.asarray(radii_m, dtype=np.float64)
    z = np.asarray(heights_m, dtype=np.float64)
    tangents = np.stack([np.diff(r), np.diff(z)], axis=1)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    seg_normals = np.stack([tangents[:, 1], -tangents[:, 0]], axis=1)  # outward for upward profiles
    vertex_normals = np.concatenate(
        [seg_normals[:1], seg_normals[:-1] + seg_normals[1:], seg_normals[-1:]]
    )
    vertex_normals /= np.linalg.norm(vertex_normals, axis=1, keepdims=True)
    offsets = 0.5 * thickness_m * vertex_normals
    pieces = []
    for i in range(len(r) - 1):
        for j in range(n_sectors):
            angles = np.linspace(2 * np.pi * j / n_sectors, 2 * np.pi * (j + 1) / n_sectors, n_arc)
            pts = [
                _ring(r[k] + sign * offsets[k, 0], z[k] + sign * offsets[k, 1], angles)
                for k in (i, i + 1)
                for sign in (-1.0, 1.0)
            ]
            pieces.append(hull(np.concatenate(pts)))
    return pieces


def capsule_chain(points_m: np.ndarray, radius_m: float) -> list[trimesh.Trimesh]:
    """Consecutive capsules through a polyline (curved handles)."""
    sphere = trimesh.creation.icosphere(subdivisions=1, radius=radius_m).vertices
    return [hull(np.concatenate([sphere + a, sphere + b])) for a, b in itertools.pairwise(points_m)]


def box(
    extents_m: tuple[float, float, float], transform: np.ndarray | None = None
) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=extents_m, transform=transform)


def extruded_polygon(polygon_xz_m: np.ndarray, thickness_m: float) -> trimesh.Trimesh:
    """A convex plate in the x–z plane, `thickness_m` along y (blades)."""
    pts = np.concatenate(
        [
            np.stack(
                [
                    polygon_xz_m[:, 0],
                    np.full(len(polygon_xz_m), s * thickness_m / 2),
                    polygon_xz_m[:, 1],
                ],
                axis=1,
            )
            for s in (-1.0, 1.0)
        ]
    )
    return hull(pts)


def _colour(rng: np.random.Generator) -> tuple[float, float, float, float]:
    r, g, b = rng.uniform(0.1, 0.9, size=3)
    return (round(float(r), 3), round(float(g), 3), round(float(b), 3), 1.0)


def _rotation_y(angle_rad: float) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    T = np.eye(4)
    T[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    return T


def mug(rng: np.random.Generator) -> list[Part]:
    r, h = rng.uniform(0.035, 0.045), rng.uniform(0.08, 0.11)
    t, t_bottom = rng.uniform(0.004, 0.006), rng.uniform(0.006, 0.009)
    body = shell_of_revolution([r - t / 2, r - t / 2], [0.0, h], t)
    body += solid_of_revolution([r - t / 2, r - t / 2], [0.0, t_bottom])
    reach, half_height = rng.uniform(0.022, 0.032), rng.uniform(0.025, min(0.035, 0.4 * h))
    radius = rng.uniform(0.005, 0.007)
    z_centre = np.clip(h * rng.uniform(0.5, 0.6), half_height + 0.012, h - half_height - 0.008)
    phi = np.linspace(-np.pi / 2, np.pi / 2, 9)
    x0 = r - t / 2  # the handle ends sink into the wall, so the part is attached
    arc = np.stack(
        [
            x0 + (reach + t / 2) * np.cos(phi),
            np.zeros_like(phi),
            z_centre + half_height * np.sin(phi),
        ],
        axis=1,
    )
    return [
        Part("body", body, CERAMIC, _colour(rng)),
        Part("handle", capsule_chain(arc, radius), CERAMIC, _colour(rng)),
    ]


def cup(rng: np.random.Generator) -> list[Part]:
    r_bottom = rng.uniform(0.026, 0.033)
    r_top = r_bottom + rng.uniform(0.006, 0.012)
    h, t, rim_h = rng.uniform(0.08, 0.12), rng.uniform(0.0025, 0.0035), rng.uniform(0.006, 0.01)
    r_rim_start = r_bottom + (r_top - r_bottom) * (h - rim_h) / h
    body = shell_of_revolution([r_bottom, r_rim_start], [0.0, h - rim_h], t)
    body += solid_of_revolution([r_bottom, r_bottom], [0.0, t])
    rim = shell_of_revolution([r_rim_start, r_top], [h - rim_h, h], 1.8 * t)
    return [Part("body", body, PLASTIC, _colour(rng)), Part("rim", rim, PLASTIC, _colour(rng))]


def bowl(rng: np.random.Generator) -> list[Part]:
    r_bottom, r_top = rng.uniform(0.03, 0.045), rng.uniform(0.06, 0.08)
    h, t, foot_h = rng.uniform(0.045, 0.07), rng.uniform(0.004, 0.005), rng.uniform(0.006, 0.01)
    s = np.linspace(0.0, 1.0, 4)
    radii = r_bottom + (r_top - r_bottom) * np.sin(np.pi * s / 2)
    heights = foot_h + (h - foot_h) * (1 - np.cos(np.pi * s / 2))
    body = shell_of_revolution(list(radii), list(heights), t, n_sectors=12)
    body += solid_of_revolution([r_bottom, r_bottom], [foot_h - t / 2, foot_h + t / 2])
    foot = shell_of_revolution([0.85 * r_bottom] * 2, [0.0, foot_h], t, n_sectors=12)
    return [Part("body", body, CERAMIC, _colour(rng)), Part("base", foot, CERAMIC, _colour(rng))]


def bottle(rng: np.random.Generator) -> list[Part]:
    r, h_body = rng.uniform(0.028, 0.04), rng.uniform(0.12, 0.18)
    h_shoulder, r_neck, h_neck = (
        rng.uniform(0.02, 0.04),
        rng.uniform(0.011, 0.015),
        rng.uniform(0.015, 0.03),
    )
    z_neck = h_body + h_shoulder
    body = solid_of_revolution(
        [r, r, 0.5 * (r + r_neck) + 0.2 * (r - r_neck), r_neck, r_neck],
        [0.0, h_body, h_body + 0.6 * h_shoulder, z_neck, z_neck + h_neck],
    )
    h_cap = rng.uniform(0.015, 0.025)
    z_top = z_neck + h_neck
    cap = solid_of_revolution([r_neck + 0.002] * 2, [z_top - 0.5 * h_cap, z_top + 0.5 * h_cap])
    return [Part("body", body, 800.0, _colour(rng)), Part("cap", cap, PLASTIC, _colour(rng))]


def pan(rng: np.random.Generator) -> list[Part]:
    r_bottom = rng.uniform(0.08, 0.10)
    r_top = r_bottom + rng.uniform(0.01, 0.02)
    h, t = rng.uniform(0.03, 0.045), rng.uniform(0.003, 0.004)
    body = shell_of_revolution([r_bottom, r_top], [0.0, h], t)
    body += solid_of_revolution([r_bottom, r_bottom], [0.0, t])
    length, width, thick = (
        rng.uniform(0.14, 0.18),
        rng.uniform(0.022, 0.03),
        rng.uniform(0.01, 0.014),
    )
    tilt = np.deg2rad(rng.uniform(5.0, 15.0))
    T = _rotation_y(-tilt)  # tips the free end up
    start = np.array([r_top - 0.01, 0.0, h - 0.6 * thick])
    T[:3, 3] = start + T[:3, :3] @ np.array([length / 2, 0.0, 0.0])
    handle = [box((length, width, thick), T)]
    return [
        Part("body", body, ALUMINIUM, _colour(rng)),
        Part("handle", handle, 1200.0, _colour(rng)),
    ]


def hammer(rng: np.random.Generator) -> list[Part]:
    r, length = rng.uniform(0.012, 0.016), rng.uniform(0.22, 0.30)
    handle = solid_of_revolution([r, r], [0.0, length], n_sides=16)
    ex, ey, ez = rng.uniform(0.09, 0.13), rng.uniform(0.022, 0.03), rng.uniform(0.022, 0.03)
    T = np.eye(4)
    T[:3, 3] = [rng.uniform(-0.01, 0.01), 0.0, length - 0.3 * ez]
    return [
        Part("handle", handle, WOOD, _colour(rng)),
        Part("head", [box((ex, ey, ez), T)], STEEL, _colour(rng)),
    ]


def knife(rng: np.random.Generator) -> list[Part]:
    lh, wy, hz = rng.uniform(0.09, 0.12), rng.uniform(0.012, 0.016), rng.uniform(0.018, 0.024)
    T = np.eye(4)
    T[:3, 3] = [-lh / 2, 0.0, 0.0]
    lb, hb, tb = rng.uniform(0.12, 0.2), rng.uniform(0.02, 0.04), rng.uniform(0.0018, 0.0025)
    outline = np.array(
        [[0.0, -0.5], [0.6, -0.5], [0.85, -0.25], [1.0, 0.2], [0.85, 0.5], [0.0, 0.5]]
    )
    blade = extruded_polygon(outline * [lb, hb] + [-0.005, 0.0], tb)
    return [
        Part("handle", [box((lh, wy, hz), T)], PLASTIC, _colour(rng)),
        Part("blade", [blade], STEEL, _colour(rng)),
    ]


def spatula(rng: np.random.Generator) -> list[Part]:
    lh, r = rng.uniform(0.15, 0.2), rng.uniform(0.006, 0.009)
    handle = capsule_chain(np.array([[-lh, 0.0, 0.0], [0.01, 0.0, 0.0]]), r)
    bx, by, bz = rng.uniform(0.08, 0.11), rng.uniform(0.06, 0.085), rng.uniform(0.0025, 0.004)
    T = _rotation_y(np.deg2rad(rng.uniform(0.0, 15.0)))  # blade bent down from the handle
    T[:3, 3] = T[:3, :3] @ np.array([bx / 2, 0.0, 0.0])
    return [
        Part("handle", handle, PLASTIC, _colour(rng)),
        Part("blade", [box((bx, by, bz), T)], PLASTIC, _colour(rng)),
    ]


def screwdriver(rng: np.random.Generator) -> list[Part]:
    r, lh = rng.uniform(0.012, 0.018), rng.uniform(0.08, 0.12)
    handle = solid_of_revolution(
        [0.8 * r, r, r, 0.7 * r], [0.0, 0.15 * lh, 0.8 * lh, lh], n_sides=16
    )
    rs, ls = rng.uniform(0.0025, 0.004), rng.uniform(0.08, 0.15)
    shaft = solid_of_revolution([rs, rs], [lh - 0.005, lh + ls], n_sides=12)
    return [
        Part("handle", handle, PLASTIC, _colour(rng)),
        Part("shaft", shaft, STEEL, _colour(rng)),
    ]


def box_object(rng: np.random.Generator) -> list[Part]:
    extents = (rng.uniform(0.04, 0.10), rng.uniform(0.05, 0.15), rng.uniform(0.03, 0.12))
    T = np.eye(4)
    T[2, 3] = extents[2] / 2
    return [Part("body", [box(extents, T)], rng.uniform(150.0, 500.0), _colour(rng))]


def can(rng: np.random.Generator) -> list[Part]:
    r, h, h_lid = rng.uniform(0.03, 0.04), rng.uniform(0.09, 0.13), rng.uniform(0.008, 0.012)
    body = solid_of_revolution([0.92 * r, r, r], [0.0, 0.006, h - h_lid])
    lid = solid_of_revolution([r, 0.9 * r], [h - h_lid, h])
    return [Part("body", body, 700.0, _colour(rng)), Part("lid", lid, 700.0, _colour(rng))]


def ball(rng: np.random.Generator) -> list[Part]:
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=rng.uniform(0.025, 0.05))
    return [Part("body", [sphere], rng.uniform(300.0, 900.0), _colour(rng))]


BUILDERS: dict[str, Callable[[np.random.Generator], list[Part]]] = {
    "mug": mug,
    "cup": cup,
    "bowl": bowl,
    "bottle": bottle,
    "pan": pan,
    "hammer": hammer,
    "knife": knife,
    "spatula": spatula,
    "screwdriver": screwdriver,
    "box": box_object,
    "can": can,
    "ball": ball,
}
PROCEDURAL_KINDS: tuple[str, ...] = tuple(BUILDERS)
