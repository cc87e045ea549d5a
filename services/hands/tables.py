"""Lookup-table builder (paper eq. base_solving_predefined_config).

For grasp type tau and widths w_l on a 1 mm grid (ascending), solve

    q*_l = argmin (J_w(q, P_c) - w_l)^2 + lambda_p * planarity(q)^2 + gamma ||q - q*_{l-1}||^2
           s.t.  q_min <= q <= q_max,  g_tau(q) = 0

warm-started from the neighbouring grid solution (q_init from the type's ``init_config``;
one sweep up the grid, then the recorded sweep back down).

* g_tau (fixed joints and linear equalities over actuated joints) is satisfied exactly by
  solving in its null space: q_act = q0 + N z.
* Joint limits (on q_full, so followers count too) enter as stiff hinge residuals and a final
  clamp.
* Pad alignment residuals (1 - n . (+-x)) turn the pads to face each other; they matter
  for hands whose thumb has more freedom than the width needs (Allegro, LEAP).
* J_w: every contact point P_c = (link, xyz, radius, pad normal) is mapped by FK. The contact
  plane normal x (closing direction) is the mean pad normal of side A minus that of side B;
  surface points are s = p + r x on side A and s = p - r x on side B; J_w = (mean s_B -
  mean s_A) . x. The planarity residuals keep each side's surface points on its plane, so a
  flat object face is touched by all contacts of that side.
* The solver is Levenberg-Marquardt on the residual vector with a forward-difference
  Jacobian evaluated as one batched FK call (float64, fixed step). Iteration counts and
  damping schedule are fixed and nothing is random, so a rebuild reproduces the tables.
"""

from __future__ import annotations

import os
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from services.hands.model import (
    GRID_STEP_M,
    TABLE_FORMAT_VERSION,
    HandModel,
    initial_config,
    load_tables,
    source_hash,
)
from services.hands.spec import ContactPoint, GraspTypeSpec

GAMMA = 1e-3  # weight of ||q - q*_{l-1}||^2 (rad^2 vs m^2: 1 mrad step ~ 0.03 mm width error)
PLANARITY_WEIGHT = 1.0
ALIGN_WEIGHT = 0.02  # pad-normal alignment with +-x: 1 rad misalignment ~ 20 mm width error
LIMIT_WEIGHT = 10.0
FD_STEP = 1e-7
FIRST_ITERS = 60
STEP_ITERS = 12


@dataclass
class TypeReport:
    name: str
    width_min_m: float
    width_max_m: float
    achieved_min_m: float
    achieved_max_m: float
    worst_width_error_m: float
    worst_planarity_m: float
    max_joint_step_rad_per_mm: float
    worst_limit_violation: float


@dataclass
class BuildReport:
    hand: str
    path: Path
    seconds: float
    types: list[TypeReport] = field(default_factory=list)


@dataclass
class ContactGeometry:
    """Batched contact geometry: surface points per side, closing axis, width, PCF."""

    s_a: torch.Tensor  # [B, Na, 3]
    s_b: torch.Tensor  # [B, Nb, 3]
    n_a: torch.Tensor  # [B, Na, 3] pad normals
    n_b: torch.Tensor  # [B, Nb, 3]
    x: torch.Tensor  # [B, 3]
    width_m: torch.Tensor  # [B]
    T_base_pcf: torch.Tensor  # [B, 4, 4]


def _contact_arrays(
    points: tuple[ContactPoint, ...],
) -> tuple[list[str], torch.Tensor, torch.Tensor, torch.Tensor]:
    links = [c.link for c in points]
    xyz = torch.tensor([c.xyz_m for c in points], dtype=torch.float64)
    r = torch.tensor([c.radius_m for c in points], dtype=torch.float64)
    n = torch.tensor([c.normal for c in points], dtype=torch.float64)
    return links, xyz, r, n


def contact_geometry(model: HandModel, gt: GraspTypeSpec, q_full: torch.Tensor) -> ContactGeometry:
    """FK the type's contact points and build the virtual contact plane and the PCF."""
    la, xa, ra, na = _contact_arrays(gt.side_a)
    lb, xb, rb, nb = _contact_arrays(gt.side_b)
    T = model.kin.link_poses(q_full, la + lb)  # [B, Na+Nb, 4, 4]
    R, t = T[..., :3, :3], T[..., :3, 3]
    local = torch.cat([xa, xb])
    normals = torch.cat([na, nb])
    p = torch.einsum("bkij,kj->bki", R, local) + t
    n = torch.einsum("bkij,kj->bki", R, normals)
    k = len(la)
    x = n[:, :k].mean(1) - n[:, k:].mean(1)
    x = x / torch.linalg.norm(x, dim=-1, keepdim=True).clamp_min(1e-12)
    s_a = p[:, :k] + ra[None, :, None] * x[:, None]
    s_b = p[:, k:] - rb[None, :, None] * x[:, None]
    c_a, c_b = s_a.mean(1), s_b.mean(1)
    width = ((c_b - c_a) * x).sum(-1)
    approach = torch.tensor(gt.approach_axis or model.spec.approach_axis, dtype=torch.float64)
    z = approach[None] - (approach[None] * x).sum(-1, keepdim=True) * x
    z = z / torch.linalg.norm(z, dim=-1, keepdim=True).clamp_min(1e-12)
    y = torch.linalg.cross(z, x)
    Tp = torch.zeros(q_full.shape[0], 4, 4, dtype=torch.float64)
    Tp[:, :3, 0], Tp[:, :3, 1], Tp[:, :3, 2] = x, y, z
    Tp[:, :3, 3] = 0.5 * (c_a + c_b)
    Tp[:, 3, 3] = 1.0
    return ContactGeometry(s_a, s_b, n[:, :k], n[:, k:], x, width, Tp)


def _constraint_basis(
    model: HandModel, gt: GraspTypeSpec, q_init: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Particular solution q0 [m] and null-space basis N [m, k] of the g_tau equalities."""
    names = model.actuated_joint_names
    m = len(names)
    rows, vals = [], []
    for j in gt.fixed_joints:
        r = np.zeros(m)
        r[names.index(j)] = 1.0
        rows.append(r)
        vals.append(q_init[names.index(j)])
    for e in gt.equalities:
        r = np.zeros(m)
        for j, c in zip(e.joints, e.coeffs, strict=True):
            r[names.index(j)] += c
        rows.append(r)
        vals.append(e.value)
    if not rows:
        return q_init.copy(), np.eye(m)
    C, d = np.array(rows), np.array(vals)
    q0 = q_init - np.linalg.pinv(C) @ (C @ q_init - d)
    _, s, Vt = np.linalg.svd(C)
    rank = int(np.sum(s > 1e-9))
    return q0, Vt[rank:].T


def solve_type(model: HandModel, gt: GraspTypeSpec) -> dict[str, np.ndarray]:
    """Solve the warm-started recursion over the width grid of one grasp type."""
    n_grid = round((gt.width_max_m - gt.width_min_m) / GRID_STEP_M) + 1
    widths = np.round(gt.width_min_m + GRID_STEP_M * np.arange(n_grid), 6)
    q_init = initial_config(model, gt)
    q0, N = _constraint_basis(model, gt, q_init)
    k = N.shape[1]
    A = torch.as_tensor(model.A_full_act)
    b = torch.as_tensor(model.b_full)
    lo, hi = torch.as_tensor(model.q_lower), torch.as_tensor(model.q_upper)
    q0_t, N_t = torch.as_tensor(q0), torch.as_tensor(N)
    eye_k = torch.eye(k, dtype=torch.float64)
    # Forward-difference perturbations: row 0 is the point itself, rows 1..k step each z_i.
    perturb = torch.cat([torch.zeros(1, k, dtype=torch.float64), FD_STEP * eye_k])

    def residuals(z: torch.Tensor, w_target: float, q_prev_act: torch.Tensor) -> torch.Tensor:
        q_act = q0_t + z @ N_t.T
        q_full = q_act @ A.T + b
        g = contact_geometry(model, gt, q_full)
        plan_a = ((g.s_a - g.s_a.mean(1, keepdim=True)) * g.x[:, None]).sum(-1)
        plan_b = ((g.s_b - g.s_b.mean(1, keepdim=True)) * g.x[:, None]).sum(-1)
        return torch.cat(
            [
                (g.width_m - w_target)[:, None],
                PLANARITY_WEIGHT * plan_a,
                PLANARITY_WEIGHT * plan_b,
                ALIGN_WEIGHT * (1.0 - (g.n_a * g.x[:, None]).sum(-1)),
                ALIGN_WEIGHT * (1.0 + (g.n_b * g.x[:, None]).sum(-1)),
                GAMMA**0.5 * (q_act - q_prev_act),
                LIMIT_WEIGHT * torch.relu(q_full - hi),
                LIMIT_WEIGHT * torch.relu(lo - q_full),
            ],
            dim=1,
        )

    def lm(z: torch.Tensor, w_target: float, q_prev_act: torch.Tensor, iters: int) -> torch.Tensor:
        mu = 1e-4
        for _ in range(iters):
            r_all = residuals(z[None] + perturb, w_target, q_prev_act)
            r = r_all[0]
            J = (r_all[1:] - r[None]).T / FD_STEP  # [n_res, k]
            H = J.T @ J
            g = J.T @ r
            cost = float(r @ r)
            step = torch.linalg.solve(H + mu * (torch.diag(torch.diag(H)) + eye_k * 1e-9), -g)
            r_new = residuals((z + step)[None], w_target, q_prev_act)[0]
            if float(r_new @ r_new) < cost:
                z = z + step
                mu = max(mu / 3.0, 1e-9)
            else:
                mu = min(mu * 10.0, 1e6)
        return z

    # Forward sweep from q_init up the grid, then a backward sweep warm-started from the top:
    # the first solve from q_init can settle in a poor local minimum (non-planar contacts),
    # and the backward recursion replaces it with the continuation from wider, well-posed
    # configurations. The backward sweep is the table.
    z = torch.zeros(k, dtype=torch.float64)
    q_prev = q0_t.clone()
    for i, w in enumerate(widths):
        z = lm(z, float(w), q_prev, FIRST_ITERS if i == 0 else STEP_ITERS)
        q_prev = q0_t + N_t @ z
    q_rows = []
    for w in widths[::-1]:
        z = lm(z, float(w), q_prev, STEP_ITERS)
        q_prev = q0_t + N_t @ z
        q_rows.append((q_prev @ A.T + b).numpy())
    q_rows = q_rows[::-1]
    q_full = np.clip(np.array(q_rows), model.q_lower, model.q_upper)
    with torch.no_grad():
        g = contact_geometry(model, gt, torch.as_tensor(q_full))
    plan = torch.cat(
        [
            ((g.s_a - g.s_a.mean(1, keepdim=True)) * g.x[:, None]).sum(-1).abs(),
            ((g.s_b - g.s_b.mean(1, keepdim=True)) * g.x[:, None]).sum(-1).abs(),
        ],
        dim=1,
    ).amax(1)
    return {
        "widths_m": widths,
        "q_full": q_full,
        "T_base_pcf": g.T_base_pcf.numpy(),
        "achieved_width_m": g.width_m.numpy(),
        "planarity_m": plan.numpy(),
        "limit_violation": np.max(
            np.maximum(np.array(q_rows) - model.q_upper, model.q_lower - np.array(q_rows)), axis=1
        ),
    }


def _type_report(gt: GraspTypeSpec, sol: dict[str, np.ndarray]) -> TypeReport:
    ach = sol["achieved_width_m"]
    steps = np.abs(np.diff(sol["q_full"], axis=0)).max() if len(ach) > 1 else 0.0
    return TypeReport(
        name=gt.name,
        width_min_m=gt.width_min_m,
        width_max_m=gt.width_max_m,
        achieved_min_m=float(ach.min()),
        achieved_max_m=float(ach.max()),
        worst_width_error_m=float(np.abs(ach - sol["widths_m"]).max()),
        worst_planarity_m=float(sol["planarity_m"].max()),
        max_joint_step_rad_per_mm=float(steps),
        worst_limit_violation=float(max(0.0, sol["limit_violation"].max())),
    )


def write_npz_atomic(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write ``arrays`` to ``path`` via a temp file in the same directory and an atomic rename,
    so an interrupted write (Ctrl-C, full disk, crash) leaves the old file or none, never a
    truncated one. The temp name is a dot file, which no hand loader reads."""
    # A unique name opened with "xb" (not mkstemp, whose 0600 mode the rename would carry
    # over) keeps the umask's permissions of a plain write.
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        with open(tmp, "xb") as f:
            np.savez_compressed(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def build_tables(hand: HandModel | str, out_path: Path | None = None) -> BuildReport:
    """Solve every grasp type of a hand (model or registered name), write ``tables.npz``
    (default: beside the spec) and attach the new tables to the model."""
    t_start = time.perf_counter()
    if isinstance(hand, str):
        from services.hands.registry import clear_cache, load_hand

        model = load_hand(hand, with_tables=False)
        clear_cache()
    else:
        model = hand
    torch.set_num_threads(1)
    sols = [solve_type(model, gt) for gt in model.spec.grasp_types]
    n_types, n = len(sols), len(model.joint_names)
    L = max(len(s["widths_m"]) for s in sols)

    def pad(a: np.ndarray) -> np.ndarray:
        # Padding repeats the last row so out-of-range interpolation stays on the table.
        return np.concatenate([a, np.repeat(a[-1:], L - len(a), axis=0)], axis=0)

    arrays = {
        "format_version": np.array(TABLE_FORMAT_VERSION),
        "type_names": np.array([g.name for g in model.spec.grasp_types]),
        "joint_names": np.array(model.joint_names),
        "grid_step_m": np.array(GRID_STEP_M),
        "grid_start_m": np.array([s["widths_m"][0] for s in sols]),
        "grid_count": np.array([len(s["widths_m"]) for s in sols], dtype=np.int64),
        "widths_m": np.stack([pad(s["widths_m"]) for s in sols]),
        "q_full": np.stack([pad(s["q_full"]) for s in sols]).reshape(n_types, L, n),
        "T_base_pcf": np.stack([pad(s["T_base_pcf"]) for s in sols]),
        "achieved_width_m": np.stack([pad(s["achieved_width_m"]) for s in sols]),
        "surface_xyz_link": model.surface_xyz_link.astype(np.float32),
        "surface_normal_link": model.surface_normal_link.astype(np.float32),
        "surface_link_index": model.surface_link_index,
        "surface_links": np.array(model.geom_links),
        "sphere_centre_link": model.sphere_centre_link,
        "sphere_radius_m": model.sphere_radius_m,
        "sphere_link_index": model.sphere_link_index,
        "sphere_links": np.array(model.geom_links),
        "source_sha256": np.array(source_hash(model.urdf_text, model.spec_text)),
    }
    path = Path(out_path) if out_path is not None else model.directory / "tables.npz"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_npz_atomic(path, arrays)
    model.tables = load_tables(path, model)
    model._sphere_table = None
    report = BuildReport(model.name, path, time.perf_counter() - t_start)
    report.types = [_type_report(gt, s) for gt, s in zip(model.spec.grasp_types, sols, strict=True)]
    return report


def format_report(report: BuildReport) -> str:
    lines = [
        f"hand {report.hand}: {len(report.types)} grasp types -> {report.path} "
        f"({report.seconds:.1f} s)",
        f"  {'type':<22} {'range [mm]':>14} {'achieved [mm]':>16} {'err [mm]':>9} "
        f"{'plan [mm]':>9} {'dq/mm':>7} {'lim':>7}",
    ]
    for t in report.types:
        lines.append(
            f"  {t.name:<22} {t.width_min_m * 1e3:6.1f}-{t.width_max_m * 1e3:<6.1f} "
            f"{t.achieved_min_m * 1e3:7.2f}-{t.achieved_max_m * 1e3:<7.2f} "
            f"{t.worst_width_error_m * 1e3:9.3f} {t.worst_planarity_m * 1e3:9.3f} "
            f"{t.max_joint_step_rad_per_mm:7.3f} {t.worst_limit_violation:7.4f}"
        )
    return "\n".join(lines)
