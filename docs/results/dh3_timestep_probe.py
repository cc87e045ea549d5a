"""Does dh3's label settle with a finer physics step, more solver iterations, softer or
anchored hand contacts, or another coupling emulation? (dh3_ceiling.md, sections 3 to 6.)

Every dh3 validation trial is run at a time step, once at the recorded pose and once with
the hand base moved 3 mm and turned 3 degrees in a random direction (the same direction as
`scorer replay`'s). Reported per step: how often the exact run repeats the recorded label
(recorded at 1/240 s) and how often the jittered run repeats the exact one. Validation only.

    python docs/results/dh3_timestep_probe.py 960 [240:200 ...]   # steps/s[:iterations]
    python docs/results/dh3_timestep_probe.py 240:50:stiffness=3e4:damping=100 240:50:anchor=1
    python docs/results/dh3_timestep_probe.py 240:50:coupling=own_finger
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from services.scorer.datagen import replay_outcomes
from services.scorer.train import load_records, record_groups
from sim_harness.execution import ExecutionOptions

ROOT = Path("data/scorer/v2/validation")
OUT = Path(__file__).with_suffix(".json")


# probe argument -> ExecutionOptions field: the hand's contact model (section 5) and its
# coupling emulation (section 6)
CONTACT = {"stiffness": "hand_contact_stiffness_n_per_m",
           "damping": "hand_contact_damping_n_s_per_m", "anchor": "hand_friction_anchor",
           "coupling": "coupling_source"}


def _labels(job: tuple[list[dict], float, float, ExecutionOptions]) -> list[int]:
    records, jitter_m, jitter_deg, options = job
    return [o.label for o in replay_outcomes(records, jitter_m, jitter_deg, options=options)]


def exact_and_jittered(pool: Executor, labels_of: Callable[[tuple], list[int]],
                       groups: list[list[dict]], setting: Any, tag: str,
                       ) -> dict[str, np.ndarray]:
    """Every group's trials run exactly and with the hand base moved 3 mm and turned 3
    degrees: {"exact": labels, "jitter": labels}. ``labels_of((group, jitter_m, jitter_deg,
    setting))`` runs one group in a worker."""
    runs = {}
    for name, jitter_m, jitter_deg in (("exact", 0.0, 0.0), ("jitter", 0.003, 3.0)):
        t0, labels = time.monotonic(), []
        jobs = [(g, jitter_m, jitter_deg, setting) for g in groups]
        for n, out in enumerate(pool.map(labels_of, jobs)):
            labels += out
            print(f"\r  {tag} {name}: objects {n + 1}/{len(groups)} "
                  f"{time.monotonic() - t0:5.0f} s", end="", file=sys.stderr, flush=True)
        print(file=sys.stderr)
        runs[name] = np.array(labels)
    return runs


def label_stats(runs: dict[str, np.ndarray], recorded: np.ndarray) -> dict[str, float]:
    """What `exact_and_jittered`'s runs say: does the exact run repeat the recorded label,
    does the jittered one repeat the exact one, and how many hold."""
    return {"trials": len(recorded),
            "exact_repeats_recorded": float(np.mean(runs["exact"] == recorded)),
            "jitter_3mm_3deg_repeats_exact": float(np.mean(runs["jitter"] == runs["exact"])),
            "positive_rate_exact": float(np.mean(runs["exact"]))}


def main(settings: list[tuple[int, int, dict[str, float | bool | str]]]) -> None:
    records = [r for r in load_records(ROOT) if r["hand"] == "dh3"]
    groups = [[records[i] for i in idx] for idx in record_groups(records).values()]
    recorded = np.array([r["label"] for g in groups for r in g])
    rows = json.loads(OUT.read_text()) if OUT.exists() else []
    with ProcessPoolExecutor(2) as pool:
        for hz, iterations, contact in settings:
            options = ExecutionOptions(time_step_s=1.0 / hz, solver_iterations=iterations,
                                       **{CONTACT[k]: v for k, v in contact.items()})
            runs = exact_and_jittered(pool, _labels, groups, options,
                                      f"1/{hz} s x {iterations}")
            rows.append({"time_step_s": 1.0 / hz, "solver_iterations": iterations,
                         **{CONTACT[k]: v for k, v in contact.items()},
                         **label_stats(runs, recorded)})
            print(json.dumps(rows[-1]))
            OUT.write_text(json.dumps(rows, indent=2) + "\n")


def _setting(arg: str) -> tuple[int, int, dict[str, float | bool | str]]:
    """'hz[:iterations][:key=value ...]', e.g. '240:50:stiffness=3e4:damping=100'."""
    hz, *rest = arg.split(":")
    iterations = int(rest.pop(0)) if rest and "=" not in rest[0] else 50
    contact: dict[str, float | bool | str] = {
        k: v if k == "coupling" else float(v) for k, v in (kv.split("=") for kv in rest)}
    unknown = set(contact) - set(CONTACT)
    if unknown:
        raise SystemExit(f"unknown contact setting {sorted(unknown)}; known: {sorted(CONTACT)}")
    if "anchor" in contact:
        contact["anchor"] = bool(contact["anchor"])
    return int(hz), iterations, contact


if __name__ == "__main__":
    main([_setting(a) for a in sys.argv[1:]] or [(960, 50, {})])
