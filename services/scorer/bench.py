"""`adavlg bench scorer`: accuracy and ROC-AUC of beta against fresh simulated outcomes, per
hand and split, for the joint, single-hand and leave-one-hand-out decision models and the two
analytic baselines (CGR probability; force closure on the extracted contacts), plus the
HOI + model throughput.

Thresholds: beta > 0.5 for the learned models (fixed, as the service uses it). The baselines
have no natural threshold; each gets the one that maximises its accuracy on the validation
split, per hand, then applied unchanged to held-out.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from services.scorer.model import load_model
from services.scorer.train import (
    HoiDataset,
    build_dataset,
    force_closure_score,
    load_records,
    predict,
    roc_auc,
)

SPLITS = ("validation", "heldout")


def _row(hand: str, split: str, model: str, score: np.ndarray, labels: np.ndarray,
         threshold: float) -> dict[str, Any]:
    pred = score > threshold
    pos = labels > 0.5
    tpr = float(pred[pos].mean()) if pos.any() else float("nan")
    tnr = float((~pred[~pos]).mean()) if (~pos).any() else float("nan")
    return {"hand": hand, "split": split, "model": model, "trials": len(labels),
            "accuracy": float(np.mean(pred == pos)), "balanced_accuracy": (tpr + tnr) / 2,
            "auc": roc_auc(score, labels), "positive_rate": float(pos.mean()),
            "threshold": float(threshold)}


def best_threshold(score: np.ndarray, labels: np.ndarray) -> float:
    """The threshold (between observed scores) with the highest accuracy on these data."""
    s = np.unique(score[np.isfinite(score)])
    if len(s) == 0:
        return 0.5
    cuts = np.concatenate([[s[0] - 1e-6], (s[:-1] + s[1:]) / 2, [s[-1] + 1e-6]])
    acc = ((score[None, :] > cuts[:, None]) == (labels > 0.5)[None, :]).mean(axis=1)
    return float(cuts[int(np.argmax(acc))])


def models_beside(weights: Path, hands: list[str]) -> dict[str, dict[str, Path]]:
    """model kind -> hand -> weights: the joint model serves every hand; single_<hand>.pt and
    loho_<hand>.pt (trained without <hand>) beside it, where present."""
    out: dict[str, dict[str, Path]] = {"joint": {h: weights for h in hands}}
    for kind, prefix in (("single", "single_"), ("leave_one_hand_out", "loho_")):
        found = {h: weights.parent / f"{prefix}{h}.pt" for h in hands}
        found = {h: p for h, p in found.items() if p.is_file()}
        if found:
            out[kind] = found
    return out


def service_requests(root: Path, objects_per_hand: int = 6,
                     candidates_per_request: int = 512) -> list[tuple]:
    """Requests like the service gets: the mapper's candidates (up to
    ``candidates_per_request``) on one object, for a few objects of every hand in ``root``."""
    from services.hands.registry import load_hand
    from services.scorer.datagen import antipodal_candidates
    from services.scorer.train import object_cloud, record_groups

    per_hand: dict[str, int] = {}
    jobs = []
    for (hand_name, kind, seed, pos, quat, _), _ in record_groups(load_records(root)).items():
        if per_hand.get(hand_name, 0) >= objects_per_hand:
            continue
        hand = load_hand(hand_name)
        pts, nrm = object_cloud(kind, seed, pos, quat)
        cg, mapped = antipodal_candidates(hand, pts, nrm)
        if mapped is not None and len(mapped.q_full):
            hand.surface_patches()  # built once per hand model, not per request
            n = candidates_per_request
            types = [mapped.grasp_type_names[t] for t in mapped.grasp_type_index[:n]]
            jobs.append((hand, mapped.T_world_base[:n], mapped.q_full[:n], types,
                         cg.widths_m[mapped.cgr_index[:n]], pts, nrm, mapped.q_preshape[:n]))
            per_hand[hand_name] = per_hand.get(hand_name, 0) + 1
    return jobs


def throughput(model: torch.nn.Module, jobs: list[tuple], threads: int = 1,
               concurrency: int = 1, part_workers: int = 1,
               candidates_per_request: int = 512) -> dict[str, float]:
    """HOI extraction + model over prepared requests, candidates per second: ``threads``
    torch/KD-tree threads per request, ``concurrency`` requests in flight (the service runs
    each request in its own worker thread, so on N cores N requests proceed at once),
    ``part_workers`` the service's pool that splits a request over idle cores
    (`scoring.PartScheduler`; 1 = every request whole)."""
    from concurrent.futures import ThreadPoolExecutor

    from services.scorer.hoi import grasp_frames, squeeze_target
    from services.scorer.scoring import PartScheduler, score_candidates

    closing = model.config.closing
    scheduler = PartScheduler(part_workers)

    def score(job: tuple) -> np.ndarray:
        hand, T, q, types, width_m, pts, nrm, q_pre = job
        with scheduler.request() as parts:
            return score_candidates(model, hand, T, q, grasp_frames(hand, types, width_m),
                                    pts, nrm, squeeze_target(q, q_pre) if closing else None,
                                    workers=threads, parts=parts, scheduler=scheduler)[0]

    torch.set_num_threads(threads)
    total = sum(len(j[1]) for j in jobs)
    with torch.inference_mode(), ThreadPoolExecutor(concurrency) as pool:
        score(jobs[0])  # warm-up (lazy allocations), not timed
        t0 = time.perf_counter()
        list(pool.map(score, jobs))
        seconds = time.perf_counter() - t0
    scheduler.shutdown()
    torch.set_num_threads(1)
    return {"candidates": total, "seconds": seconds, "candidates_per_s": total / seconds,
            "torch_threads": threads, "concurrent_requests": concurrency,
            "part_workers": part_workers, "requests": len(jobs),
            "candidates_per_request": candidates_per_request}


# (torch threads, requests in flight, part workers). The service's pool has one worker per
# core (2 here): the last two settings are the service as deployed, with one client and
# with two; the first three are every request whole, as before the pool.
SPEED_SETTINGS = ((1, 1, 1), (2, 1, 1), (1, 2, 1), (1, 1, 2), (1, 2, 2))
SERVED_SETTING = (1, 2, 2)
SPEED_REPEATS = 5  # timed passes per setting


def throughput_runs(model: torch.nn.Module, jobs: list[tuple], repeats: int = SPEED_REPEATS,
                    settings: tuple[tuple[int, int, int], ...] = SPEED_SETTINGS,
                    ) -> list[dict[str, Any]]:
    """`throughput` of every (threads, concurrency, part workers) setting, ``repeats`` passes
    each, the settings taking turns so that a slow spell of the machine (a shared VM's speed
    drifts by tens of percent within minutes) hits them alike. Per setting: its median pass
    (the upper middle one for an even count), with every pass's rate in
    ``candidates_per_s_runs``."""
    runs: dict[tuple[int, int, int], list[dict[str, Any]]] = {s: [] for s in settings}
    for _ in range(repeats):
        for threads, concurrency, part_workers in settings:
            runs[(threads, concurrency, part_workers)].append(
                throughput(model, jobs, threads=threads, concurrency=concurrency,
                           part_workers=part_workers))
    out = []
    for passes in runs.values():
        median = sorted(passes, key=lambda p: p["candidates_per_s"])[len(passes) // 2]
        out.append({**median, "candidates_per_s_runs": [p["candidates_per_s"] for p in passes],
                    "repeats": len(passes)})
    return out


def roc_points(score: np.ndarray, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(false-positive rate, true-positive rate) at every distinct threshold, high to low.
    Tied scores move together (a diagonal step), so the area under the curve is `roc_auc`'s
    whatever order the trials come in."""
    order = np.argsort(-score, kind="stable")
    s, y = score[order], labels[order] > 0.5
    last_of_tie = np.append(s[1:] != s[:-1], True)
    tpr = np.concatenate([[0.0], (np.cumsum(y) / max(y.sum(), 1))[last_of_tie]])
    fpr = np.concatenate([[0.0], (np.cumsum(~y) / max((~y).sum(), 1))[last_of_tie]])
    return fpr, tpr


def plot_roc(curves: dict[tuple[str, str, str], tuple[np.ndarray, np.ndarray]],
             path: Path) -> None:
    """One panel per hand on held-out objects (validation when there is no held-out)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    split = "heldout" if any(k[0] == "heldout" for k in curves) else "validation"
    hands = sorted({k[1] for k in curves if k[0] == split})
    fig, axes = plt.subplots(1, len(hands), figsize=(4 * len(hands), 4), squeeze=False)
    for ax, hand in zip(axes[0], hands, strict=True):
        for (s, h, model), (score, labels) in sorted(curves.items()):
            if (s, h) != (split, hand):
                continue
            fpr, tpr = roc_points(score, labels)
            ax.plot(fpr, tpr, label=f"{model} ({roc_auc(score, labels):.2f})",
                    linestyle="--" if model in ("cgr_probability", "force_closure") else "-")
        ax.plot([0, 1], [0, 1], color="0.8", linewidth=0.8)
        ax.set(title=f"{hand}, {split} objects", xlabel="false-positive rate",
               ylabel="true-positive rate", xlim=(0, 1), ylim=(0, 1))
        ax.legend(loc="lower right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_scorer_bench(weights: Path, data_root: Path, roc_png: Path | None = None,
                     speed_repeats: int = SPEED_REPEATS) -> dict[str, Any]:
    records = {split: load_records(data_root / split) for split in SPLITS
               if (data_root / split).is_dir()}
    hands = sorted({r["hand"] for recs in records.values() for r in recs})
    kinds = models_beside(weights, hands)
    models = {p: load_model(p) for per_hand in kinds.values() for p in per_hand.values()}
    # with the closing channels when any model takes them (the others ignore them)
    closing = any(m.config.closing for m in models.values())
    data: dict[str, HoiDataset] = {split: build_dataset(recs, closing=closing)
                                   for split, recs in records.items()}
    rows: list[dict[str, Any]] = []
    baseline_thr: dict[tuple[str, str], float] = {}
    curves: dict[tuple[str, str, str], tuple[np.ndarray, np.ndarray]] = {}
    for split, ds in data.items():
        for kind, per_hand in kinds.items():
            cache: dict[Path, np.ndarray] = {}
            for hand, path in per_hand.items():
                if path not in cache:
                    cache[path] = predict(models[path], ds.features, ds.mask, ds.up_grasp,
                                          ds.object_grasp, ds.counts)
                sel = ds.hands == hand
                rows.append(_row(hand, split, kind, cache[path][sel], ds.labels[sel], 0.5))
                curves[(split, hand, kind)] = (cache[path][sel], ds.labels[sel])
        fc = force_closure_score(ds)
        for name, score in (("cgr_probability", ds.cgr_probability), ("force_closure", fc)):
            for hand in hands:
                sel = (ds.hands == hand) & np.isfinite(score)
                if not sel.any():
                    continue
                key = (name, hand)
                if key not in baseline_thr:  # validation comes first: chosen there only
                    baseline_thr[key] = best_threshold(score[sel], ds.labels[sel])
                rows.append(_row(hand, split, name, score[sel], ds.labels[sel],
                                 baseline_thr[key]))
                curves[(split, hand, name)] = (score[sel], ds.labels[sel])
    if roc_png is not None:
        plot_roc(curves, roc_png)
    jobs = service_requests(data_root / ("heldout" if "heldout" in data else next(iter(data))))
    model = models[weights]
    speed = throughput_runs(model, jobs, repeats=speed_repeats)
    # The figure that counts is the service as deployed: one thread per request, as many
    # requests in flight as there are cores (2 here), the part pool on.
    served = speed[SPEED_SETTINGS.index(SERVED_SETTING)]
    alone = speed[SPEED_SETTINGS.index((1, 1, SERVED_SETTING[2]))]
    return {"rows": rows, "candidates_per_s": served["candidates_per_s"],
            "candidates_per_s_one_client": alone["candidates_per_s"], "speed": speed,
            "models": {k: {h: str(p) for h, p in v.items()} for k, v in kinds.items()}}


def _spread(setting: dict[str, Any]) -> str:
    """' (min-max/s over N passes)' for a setting measured more than once, else ''."""
    runs = setting.get("candidates_per_s_runs", [])
    if len(runs) < 2:
        return ""
    return f" ({min(runs):,.0f}-{max(runs):,.0f}/s over {len(runs)} passes)"


def markdown(result: dict[str, Any], roc_png_name: str = "scorer.png") -> str:
    sp = result["speed"]
    lines = [f"![ROC curves on held-out objects]({roc_png_name})", "",
             f"Weights `{result.get('weights', '')}`; `{result.get('command', '')}`; commit "
             f"`{result.get('commit', '')}`.", "",
             "beta > 0.5 for the learned models; each baseline's threshold is the most "
             "accurate one on validation, per hand, reused on held-out. *joint*: one model "
             "trained on all four hands; *single*: trained on that hand only; "
             "*leave_one_hand_out*: trained on the other three hands, never on this one.", "",
             f"HOI + model on {sp[0]['requests']} service-like requests (up to "
             f"{sp[0]['candidates_per_request']} mapper candidates on a held-out object, "
             f"{sp[0]['candidates']} in all): **{result['candidates_per_s']:,.0f} candidates/s** "
             "as served (one thread per request, 2 requests in flight on the 2 cores, a lone "
             "request split over idle cores)"
             + (f", **{result['candidates_per_s_one_client']:,.0f}/s** as served to one client "
                "(1 request in flight)" if "candidates_per_s_one_client" in result else "")
             + "; "
             + "; ".join(f"{s['candidates_per_s']:,.0f}/s with {s['torch_threads']} thread(s) "
                         f"x {s['concurrent_requests']} request(s) in flight"
                         + (f", pool of {s['part_workers']}" if s.get("part_workers", 1) > 1
                            else ", each whole")
                         + _spread(s) for s in sp)
             + ". Each figure is the median of its timed passes (their range in parentheses); the "
             "settings take turns, pass by pass.", "",
             "| hand | split | model | trials | positive | accuracy | balanced acc. | ROC-AUC |",
             "|---|---|---|---|---|---|---|---|"]
    for r in sorted(result["rows"], key=lambda r: (r["split"], r["hand"], r["model"])):
        lines.append(f"| {r['hand']} | {r['split']} | {r['model']} | {r['trials']} | "
                     f"{r['positive_rate']:.0%} | {r['accuracy']:.1%} | "
                     f"{r['balanced_accuracy']:.1%} | {r['auc']:.3f} |")
    return "\n".join(lines) + "\n"


def write(result: dict[str, Any], out: Path) -> None:
    out.write_text(json.dumps(result, indent=2) + "\n")
    out.with_suffix(".md").write_text(markdown(result, out.with_suffix(".png").name))
