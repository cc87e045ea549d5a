"""Batched forward kinematics for hand models (pytorch-kinematics, float64) plus the geometry
derived from URDF collision primitives: collision spheres and surface samples with normals.

pytorch-kinematics ignores ``<mimic>``, so every function here takes the *full* joint vector
``q_full`` in the chain's joint order; ``coupling_matrix`` expands actuated joints into it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytorch_kinematics as pk
import torch

from services.hands.spec import CollisionPrimitive, CollisionSphere, HandSpec, UrdfInfo


@dataclass
class Kinematics:
    """A pytorch-kinematics chain with the base-frame correction and link index lookup."""

    chain: pk.Chain
    joint_names: list[str]
    base_link: str
    T_root_base_inv: torch.Tensor  # [4, 4]; identity when the base link is the URDF root

    def link_poses(self, q_full: torch.Tensor, links: list[str]) -> torch.Tensor:
        """Poses of ``links`` in the hand base frame: [B, L, 4, 4] for q_full [B, n]."""
        idx = self.chain.get_frame_indices(*links)
        T_root_all = self.chain.forward_kinematics_tensor(q_full)  # [F, B, 4, 4]
        T_root_links = T_root_all[idx].transpose(0, 1)  # [B, L, 4, 4]
        return self.T_root_base_inv @ T_root_links


def build_kinematics(urdf_text: str, base_link: str) -> Kinematics:
    # lxml rejects str input that carries an XML encoding declaration, so pass bytes.
    chain = pk.build_chain_from_urdf(urdf_text.encode()).to(dtype=torch.float64)
    names = list(chain.get_joint_parameter_names())
    zero = torch.zeros(1, len(names), dtype=torch.float64)
    root_idx = chain.get_frame_indices(base_link)
    T_root_base = chain.forward_kinematics_tensor(zero)[root_idx][0, 0]
    return Kinematics(chain, names, base_link, torch.linalg.inv(T_root_base))


def coupling_matrix(spec: HandSpec, joint_names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """A [n_full, n_act], b [n_full] with q_full = A q_act + b (mimic couplings expanded)."""
    n, m = len(joint_names), len(spec.actuated_joints)
    pos = {j: i for i, j in enumerate(joint_names)}
    A, b = np.zeros((n, m)), np.zeros(n)
    for k, j in enumerate(spec.actuated_joints):
        A[pos[j], k] = 1.0
    for c in spec.couplings:
        k = spec.actuated_joints.index(c.leader)
        A[pos[c.follower], k] = c.ratio
        b[pos[c.follower]] = c.offset
    return A, b


def joint_limits(urdf: UrdfInfo, joint_names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    lo = np.array([urdf.joints[j].lower for j in joint_names])
    hi = np.array([urdf.joints[j].upper for j in joint_names])
    return lo, hi


# ------------------------------------------------------------------ geometry from primitives


MAX_BOX_CELL_M = 0.032


def spheres_from_primitives(prims: list[CollisionPrimitive]) -> list[CollisionSphere]:
    """Cover every primitive with spheres (conservative: the union contains the primitive).

    Capsules: spheres of the capsule radius along the axis, spaced <= 1.5 radius (the surface
    between neighbours sags by <= 0.34 r, well inside the mapper's penetration margin for
    finger-sized capsules). Boxes: a grid of cells about 0.75 x the thinnest extent (at most
    MAX_BOX_CELL_M), one sphere circumscribing each shell cell; plate-like boxes get a single
    layer whose faces bulge by at most ~46 % of the half thickness.
    """
    out: list[CollisionSphere] = []
    for p in prims:
        R, t = p.T_link_geom[:3, :3], p.T_link_geom[:3, 3]
        if p.kind == "capsule":
            r, length = p.size
            n = max(1, int(np.ceil(length / (1.5 * r))) + 1)
            zs = np.linspace(-length / 2, length / 2, n) if n > 1 else np.zeros(1)
            local = np.stack([np.zeros(n), np.zeros(n), zs], axis=1)
            radii = np.full(n, r)
        else:
            ext = np.asarray(p.size, dtype=float)
            # Cells of ~0.75 x the thinnest extent (one layer for plate-like boxes), capped at
            # MAX_BOX_CELL_M so that housings do not produce huge spheres, which would widen
            # the mapper's distance-field band and over-inflate the hull.
            cell = min(max(0.75 * ext.min(), 0.1 * ext.max()), MAX_BOX_CELL_M)
            counts = np.maximum(1, np.ceil(ext / cell - 1e-9).astype(int))
            thin = int(np.argmin(ext))
            if ext[thin] <= 2 * MAX_BOX_CELL_M:
                # One layer through plates and pads: a second layer would push the spheres'
                # bulge past the contact faces (and the mapper's penetration margin).
                counts[thin] = 1
            axes = [
                -e / 2 + (e / c) * (np.arange(c) + 0.5) for e, c in zip(ext, counts, strict=True)
            ]
            idx = np.stack(np.meshgrid(*[np.arange(c) for c in counts], indexing="ij"), -1)
            idx = idx.reshape(-1, 3)
            # Interior cells are enclosed by the shell cells, so only the shell is kept.
            shell = np.any((idx == 0) | (idx == counts - 1), axis=1)
            idx = idx[shell]
            local = np.stack([axes[k][idx[:, k]] for k in range(3)], axis=1)
            radii = np.full(len(local), float(np.linalg.norm(ext / counts / 2)))
        centres = local @ R.T + t
        out.extend(
            CollisionSphere(p.link, tuple(map(float, c)), float(r))
            for c, r in zip(centres, radii, strict=True)
        )
    return out


def _fibonacci_sphere(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    theta = np.pi * (1 + 5**0.5) * i
    return np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], 1)


def surface_samples(
    prims: list[CollisionPrimitive], links: list[str], spacing_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Deterministic surface points/outward normals in link frames: (xyz [P,3], n [P,3],
    link index [P] into ``links``). Roughly one point per spacing_m^2 of surface."""
    pts, nrm, idx = [], [], []
    for p in prims:
        R, t = p.T_link_geom[:3, :3], p.T_link_geom[:3, 3]
        if p.kind == "capsule":
            r, length = p.size
            n_ring = max(8, int(np.ceil(2 * np.pi * r / spacing_m)))
            n_len = max(1, int(np.ceil(length / spacing_m)) + 1) if length > 0 else 0
            ang = 2 * np.pi * np.arange(n_ring) / n_ring
            ring = np.stack([np.cos(ang), np.sin(ang), np.zeros(n_ring)], 1)
            zs = np.linspace(-length / 2, length / 2, n_len) if n_len > 1 else np.zeros(n_len)
            cyl_n = np.repeat(ring[None], len(zs), 0).reshape(-1, 3)
            cyl_p = cyl_n * r + np.repeat(zs, n_ring)[:, None] * np.array([0, 0, 1.0])
            n_cap = max(8, int(np.ceil(4 * np.pi * r * r / spacing_m**2)))
            s = _fibonacci_sphere(n_cap)
            s_p = s * r + np.where(s[:, 2:3] >= 0, 1.0, -1.0) * np.array([0, 0, length / 2])
            lp, ln = np.concatenate([cyl_p, s_p]), np.concatenate([cyl_n, s])
        else:
            ext = np.asarray(p.size, dtype=float)
            lp_list, ln_list = [], []
            for a in range(3):
                b, c = [k for k in range(3) if k != a]
                nb = max(2, int(np.ceil(ext[b] / spacing_m)) + 1)
                nc = max(2, int(np.ceil(ext[c] / spacing_m)) + 1)
                gb, gc = np.meshgrid(
                    np.linspace(-ext[b] / 2, ext[b] / 2, nb),
                    np.linspace(-ext[c] / 2, ext[c] / 2, nc),
                    indexing="ij",
                )
                for sgn in (-1.0, 1.0):
                    face = np.zeros((nb * nc, 3))
                    face[:, a] = sgn * ext[a] / 2
                    face[:, b], face[:, c] = gb.ravel(), gc.ravel()
                    normal = np.zeros((nb * nc, 3))
                    normal[:, a] = sgn
                    lp_list.append(face)
                    ln_list.append(normal)
            lp, ln = np.concatenate(lp_list), np.concatenate(ln_list)
        pts.append(lp @ R.T + t)
        nrm.append(ln @ R.T)
        idx.append(np.full(len(lp), links.index(p.link)))
    return (np.concatenate(pts), np.concatenate(nrm), np.concatenate(idx).astype(np.int64))


def transform_points(
    T_links: np.ndarray, local_xyz: np.ndarray, link_idx: np.ndarray, rotate_only: bool = False
) -> np.ndarray:
    """Map link-frame points [P,3] (each attached to link link_idx[P]) through per-batch link
    poses T_links [B, L, 4, 4] -> [B, P, 3]."""
    R = T_links[:, link_idx, :3, :3]  # [B, P, 3, 3]
    out = np.einsum("bpij,pj->bpi", R, local_xyz)
    if not rotate_only:
        out = out + T_links[:, link_idx][..., :3, 3]
    return out
