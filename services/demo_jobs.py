"""The main job `make demo` runs against a live stack, through the public SDK only.

Interface mode on every hand the deployment serves: a box on a table, analytic antipodal CGRs
across its faces, ranked hand grasps back; a picture of each hand's best grasp is written.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from adavlg.client import AdavlgError, GraspClient, PlanResult, cgr_array

BOX_SIZE_M = np.array([0.05, 0.07, 0.10])  # x, y, z; resting on the table at z = 0


def box_surface(size_m: np.ndarray, spacing_m: float = 0.004) -> tuple[np.ndarray, np.ndarray]:
    """Points and outward normals on the surface of an axis-aligned box standing on z = 0."""
    half = size_m / 2
    pts, nrm = [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            u, v = [a for a in range(3) if a != axis]
            gu = np.arange(-half[u], half[u] + 1e-9, spacing_m)
            gv = np.arange(-half[v], half[v] + 1e-9, spacing_m)
            uu, vv = np.meshgrid(gu, gv, indexing="ij")
            face = np.zeros((uu.size, 3))
            face[:, axis] = sign * half[axis]
            face[:, u], face[:, v] = uu.ravel(), vv.ravel()
            n = np.zeros_like(face)
            n[:, axis] = sign
            pts.append(face)
            nrm.append(n)
    points = np.concatenate(pts)
    points[:, 2] += half[2]
    return points, np.concatenate(nrm)


def box_cgrs(size_m: np.ndarray, n_per_pair: int = 40, seed: int = 0) -> dict[str, np.ndarray]:
    """Antipodal CGRs across the two pairs of vertical faces, approached from above and sides.

    For faces +-x: contacts on the -x face, baseline +x (width = size x), approaches -z (from
    above) and +-y (from the sides); likewise for the +-y faces.
    """
    rng = np.random.default_rng(seed)
    half = size_m / 2
    out: dict[str, list[np.ndarray]] = {"p": [], "a": [], "b": [], "w": [], "prob": []}
    for axis, other in ((0, 1), (1, 0)):
        base = np.zeros(3)
        base[axis] = 1.0
        for approach in (np.array([0, 0, -1.0]), np.eye(3)[other], -np.eye(3)[other]):
            p = np.zeros((n_per_pair, 3))
            p[:, axis] = -half[axis]
            p[:, other] = rng.uniform(-0.6, 0.6, n_per_pair) * half[other]
            # Contacts near the top for a top approach, mid-height for side approaches.
            lo, hi = (0.55, 0.9) if approach[2] < 0 else (0.3, 0.7)
            p[:, 2] = rng.uniform(lo, hi, n_per_pair) * size_m[2]
            out["p"].append(p)
            out["a"].append(np.tile(approach, (n_per_pair, 1)))
            out["b"].append(np.tile(base, (n_per_pair, 1)))
            out["w"].append(np.full(n_per_pair, size_m[axis]))
            # Prefer contacts near the face centre line (a simple, honest analytic prior).
            centred = 1 - np.abs(p[:, other]) / half[other]
            out["prob"].append(0.5 + 0.5 * centred)
    return {k: np.concatenate(v) for k, v in out.items()}


def draw_grasps(results: dict[str, PlanResult], points: np.ndarray, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from services.hands.registry import load_hand

    fig = plt.figure(figsize=(4.2 * len(results), 4.4))
    for i, (name, res) in enumerate(results.items()):
        ax = fig.add_subplot(1, len(results), i + 1, projection="3d")
        ax.scatter(*points[::2].T, s=1, c="tab:gray", alpha=0.5)
        if len(res):
            model = load_hand(name)
            pts, _, _ = model.surface_points_at(res.joint_positions[:1])
            T = res.T_world_base[0]
            world = pts[0] @ T[:3, :3].T + T[:3, 3]
            ax.scatter(*world[::3].T, s=1, c="tab:blue")
            ax.set_title(f"{name}: {res.grasp_types[0]}\nscore {res.scores[0]:.2f}, "
                         f"{len(res)} grasps", fontsize=9)
        ax.set_box_aspect((1, 1, 1))
        lim = 0.12
        ax.set(xlim=(-lim, lim), ylim=(-lim, lim), zlim=(0, 2 * lim))
        ax.view_init(elev=25, azim=-60)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main_job(client: GraspClient, out_dir: Path) -> int:
    points, normals = box_surface(BOX_SIZE_M)
    c = box_cgrs(BOX_SIZE_M)
    cgrs = cgr_array(c["p"], c["a"], c["b"], c["w"], c["prob"])
    hands = [h["name"] for h in client.list_hands()]
    print(f"\ndemo: interface mode on a {BOX_SIZE_M * 100} cm box, {len(c['w'])} CGRs, "
          f"hands: {', '.join(hands)}\n")
    print(f"  {'hand':<10} {'grasps':>6} {'best type':<20} {'score':>5} {'depth':>6} "
          f"{'ranking':<16} {'mapper ms':>9} {'total ms':>9}")
    results: dict[str, PlanResult] = {}
    failures = 0
    for name in hands:
        try:
            res = client.plan_interface(name, points, cgrs, object_normals=normals,
                                        table_z_m=0.0, max_candidates=64,
                                        approach_cone_axis=(0, 0, -1),
                                        max_approach_angle_deg=90)
        except AdavlgError as exc:
            print(f"  {name:<10} error: {exc}")
            failures += 1
            continue
        results[name] = res
        best = res.grasps[0] if len(res) else None
        print(f"  {name:<10} {len(res):>6} {(best.grasp_type if best else '-'):<20} "
              f"{(best.score if best else 0):>5.2f} "
              f"{(best.depth_offset_m if best else 0):>6.3f} {res.ranking:<16} "
              f"{res.stage_ms.get('mapper', 0):>9.1f} {res.total_ms:>9.1f}")
        if not len(res):
            failures += 1
    if results:
        path = out_dir / "interface_grasps.png"
        draw_grasps(results, points, path)
        print(f"\ndemo: wrote {path}")
    return 1 if failures else 0
