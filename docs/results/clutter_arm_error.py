"""How the top grasp holds up when the arm misses it: held-out clutter trials of
`adavlg bench clutter --arm-error-mm D --arm-error-deg A` paired scene by scene with the same
ranking's trials at no error. Reporting only: nothing is chosen on held-out objects.

    python docs/results/clutter_arm_error.py    # table on stdout, clutter_arm_error.png

Written up in `arm_error.md`.
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

HERE = Path(__file__).resolve().parent
RECORDS = HERE / "clutter_arm_error.trials.jsonl"
HANDS = ("parallel", "dh3", "allegro", "inspire")


def load() -> dict[tuple[str, float, float], dict[tuple[str, str, int], bool]]:
    """(ranking, error_mm, error_deg) -> (hand, level, scene seed) -> success."""
    runs: dict[tuple[str, float, float], dict[tuple[str, str, int], bool]] = defaultdict(dict)
    for line in RECORDS.read_text().splitlines():
        r = json.loads(line)
        m, deg = r.get("settings", {}).get("arm_error_m_deg", [0.0, 0.0])
        # a trial without candidates names no ranking: the model it asked for tells which run
        ranking = r["ranking"] or ("scorer_type_prior" if r.get("scorer_weights")
                                   else "cgr_type_prior")
        runs[(ranking, round(m * 1000, 3), deg)][(r["hand"], r["level"], r["scene_seed"])] \
            = r["outcome"] == "success"
    return runs


def main() -> None:
    runs = load()
    lines = ["| ranking | arm error | " + " | ".join(HANDS) + " | all (trials) | "
             "lost / gained vs no error |", "|---|---|" + "---|" * (len(HANDS) + 2)]
    for key in sorted(runs, key=lambda k: (k[0] != "scorer_type_prior", k)):
        ranking, mm, deg = key
        trials = runs[key]
        base = runs.get((ranking, 0.0, 0.0), {})
        cells = []
        for hand in HANDS:
            mine = [ok for (h, _, _), ok in trials.items() if h == hand]
            cells.append(f"{sum(mine) / len(mine):.1%}" if mine else "-")
        paired = [k for k in trials if k in base]
        lost = sum(base[k] and not trials[k] for k in paired)
        gained = sum(trials[k] and not base[k] for k in paired)
        flips = "" if (mm, deg) == (0.0, 0.0) else f"{lost} / {gained} of {len(paired)}"
        lines.append(f"| {ranking} | {mm:g} mm / {deg:g}° | " + " | ".join(cells)
                     + f" | {sum(trials.values()) / len(trials):.1%} ({len(trials)}) | {flips} |")
    print("\n".join(lines))
    plot(runs)


def plot(runs: dict[tuple[str, float, float], dict[tuple[str, str, int], bool]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = dict(zip((*HANDS, "all"), ("tab:blue", "tab:orange", "tab:green", "tab:red",
                                          "black"), strict=True))
    fig, ax = plt.subplots(figsize=(8.5, 4))
    for ranking, style in (("scorer_type_prior", "-o"), ("cgr_type_prior", "--s")):
        keys = sorted(k for k in runs if k[0] == ranking)
        if not keys:
            continue
        for hand in (*HANDS, "all"):
            xs, ys = [], []
            for k in keys:
                mine = [ok for (h, _, _), ok in runs[k].items() if hand in ("all", h)]
                xs.append(f"{k[1]:g} mm / {k[2]:g}°")
                ys.append(100 * sum(mine) / len(mine))
            ax.plot(xs, ys, style, label=f"{hand}, {ranking}", color=colours[hand],
                    linewidth=2.5 if hand == "all" else 1, alpha=1 if hand == "all" else 0.7)
    ax.set_xlabel("arm error (executed pose vs planned)")
    ax.set_ylabel("top-1 success, held-out clutter (%)")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(HERE / "clutter_arm_error.png", dpi=120)


if __name__ == "__main__":
    main()
