"""dh3-only probe (docs/results/dh3_ceiling.md, section 16): how does dh3 validation accuracy
grow with the number of training objects? Section 13's plain recipe (rendered clouds as
served, object context, natural label weights, 2 mm coordinate noise, up to 30 % of the
contacts dropped, AdamW lr 3e-3, cosine) on a random ``FRACTION`` of dh3's training
*objects* (the trials of an object stay together: validation is on other objects), with the
epochs scaled by 1 / FRACTION so every run takes the same number of gradient steps as the
full run's 40 epochs. Validation only. From the repository root:
``python docs/results/dh3_learning_curve_probe.py FRACTION [SEED]`` (e.g. ``0.25``, ``0.5``);
results are added to ``dh3_learning_curve_probe.json``. ``... plot`` draws them with the
full-data runs of section 14 (``dh3_outcome_heads_probe.json``) and the line through them
into ``dh3_learning_curve_probe.png``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import torch

import services.scorer.train as train_lib
from services.scorer.model import ModelConfig

sys.path.insert(0, str(Path(__file__).parent))
from dh3_ceiling_mesh_probe import (  # section 1's loader
    ROOTS,
    dh3_dataset,
    ordered_records,
    store_result,
)
from dh3_outcome_heads_probe import CACHE  # section 13's rendered cache

FULL_EPOCHS = 40


def trial_objects(roots: list[str], labels: np.ndarray) -> np.ndarray:
    """str [N]: each dh3 trial's object (kind and seed), in the order `dh3_dataset` builds
    the trials (`build_dataset`: group by group), checked against that dataset's labels."""
    records = [r for root in roots for r in train_lib.load_records(Path(root))
               if r["hand"] == "dh3"]
    ordered = ordered_records(records, labels, CACHE)
    return np.array([f"{r['object_kind']}/{r['object_seed']}" for r in ordered])


def main(fraction: float, seed: int = 0) -> None:
    if not 0 < fraction <= 1:
        raise SystemExit(f"FRACTION must be in (0, 1], not {fraction}")
    train = dh3_dataset(ROOTS, CACHE / "train.npz", "rendered")
    val = dh3_dataset(["data/scorer/v2/validation"], CACHE / "validation.npz", "rendered")
    objects = trial_objects(ROOTS, train.labels)
    names = np.unique(objects)
    chosen = np.random.default_rng(seed).permutation(names)[:max(1, round(fraction * len(names)))]
    part = train.subset(np.isin(objects, chosen))
    epochs = round(FULL_EPOCHS / fraction)
    torch.set_num_threads(1)
    card = train_lib.train_with_card(
        part, ["dh3"], Path(f"/tmp/dh3_learning_curve/fraction{fraction:g}_seed{seed}.pt"),
        ModelConfig(object_context=True), epochs=epochs, lr=3e-3, evals={"validation": val},
        provenance={"objects": len(chosen), "of_objects": len(names)}, coord_sigma_m=0.002,
        contact_dropout=0.3, label_weights="natural", seed=seed)
    result = {"fraction": fraction, "seed": seed, "objects": len(chosen),
              "of_objects": len(names), "trials": len(part), "epochs": epochs,
              "training_seconds": card["training_seconds"],
              **{name: rows["dh3"] for name, rows in card["eval"].items()}}
    store_result(__file__, f"fraction {fraction:g}, seed {seed}", result)


def plot() -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    here = Path(__file__)
    runs = json.loads(here.with_suffix(".json").read_text()).values()
    full = [r for k, r in json.loads((here.parent / "dh3_outcome_heads_probe.json").read_text())
            .items() if k.startswith("plain")]
    objects = np.array([r["objects"] for r in runs] + [1066] * len(full), float)
    accuracy = 100 * np.array([r["validation"]["accuracy"] for r in [*runs, *full]])
    x = np.log2(objects)
    mean_x = np.unique(x)
    mean_y = np.array([accuracy[x == v].mean() for v in mean_x])
    slope, intercept = np.polyfit(mean_x, mean_y, 1)
    line_x = np.linspace(mean_x[0], np.log2(4 * 1066), 50)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.scatter(2 ** x, accuracy, label="runs (seed 0; full data: seeds 0 and 1)", zorder=3)
    ax.plot(2 ** line_x, intercept + slope * line_x, "--",
            label=f"line through the means: {slope:+.1f} points per doubling")
    more = json.loads((here.parent / "dh3_more_objects_probe.json").read_text())
    # sections 17 and 19 (seeds 0 and 1): 1,066 + 711 and 2,031 distinct objects ("kinds")
    objects_1 = 1066 + more["by object kind"]["objects"]["not_in_old"]
    for prefix, n, marker, colour, label in (
            ("1066 new shards", objects_1, "s", "C2", "section 17, checkpoint 1 (new trials)"),
            ("fill", 2031, "D", "C3", "section 19: + every training random URDF")):
        runs_n = [r for k, r in more.items() if k.startswith(prefix)]
        ax.scatter([n] * len(runs_n), [100 * r["validation"]["accuracy"] for r in runs_n],
                   marker=marker, color=colour, zorder=3, label=f"{label}, seeds 0 and 1")
    print(f"line at {objects_1} objects: {intercept + slope * np.log2(objects_1):.1f} %")
    ax.axhline(88, color="grey", lw=0.8, ls=":", label="88 % (the rule)")
    ax.axhline(89.9, color="red", lw=0.8, ls=":", label="3 mm ideal (section 8)")
    ax.set_xscale("log", base=2)
    ax.set_xlabel("dh3 training objects")
    ax.set_ylabel("dh3 validation accuracy (%)")
    ax.set_title("dh3-only model (section 13 recipe): accuracy against data")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(here.with_suffix(".png"), dpi=120)
    at = [intercept + slope * np.log2(n * 1066) for n in (2, 4)]
    print(f"{slope:.2f} points per doubling; at 2x / 4x the objects: {at[0]:.1f} / {at[1]:.1f} %")


if __name__ == "__main__":
    if sys.argv[1:2] == ["plot"]:
        plot()
        raise SystemExit
    main(*(float(a) if i == 0 else int(a) for i, a in enumerate(sys.argv[1:3])))
