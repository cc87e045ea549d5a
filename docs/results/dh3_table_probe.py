"""Does the table decide dh3's flips? (dh3_ceiling.md, section 20.)

Every dh3 validation trial replayed exactly (the protocol), recording whether any hand link
touches the table during approach, close and squeeze (before the lift) and the largest total
normal force (N) the table puts on the hand then. Crossed with section 8's replays
(``dh3_neighbourhood_probe.json``) and the served model H's beta. Validation only. Results
in ``dh3_table_probe.json``; from the repository root:

    python docs/results/dh3_table_probe.py            # replay, then report
    python docs/results/dh3_table_probe.py --report   # report what is stored
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import dh3_neighbourhood_probe as nb  # section 8's trial order, replays and beta
import numpy as np
import pybullet as p

from services.scorer.datagen import replay_outcomes
from services.scorer.train import load_records, record_groups

OUT = Path(__file__).with_suffix(".json")


# Per-process probe state: the table of the running trial, whether the hand is closing, and
# what the table did to it so far.
_STATE: dict[str, Any] = {"table": None, "closing": False, "touch": False, "force_n": 0.0}
_ROWS: list[list[float]] = []


def _record_table(body: int, cid: int) -> None:
    pts = p.getContactPoints(body, _STATE["table"], physicsClientId=cid)
    if pts:
        _STATE["touch"] = True
        _STATE["force_n"] = max(_STATE["force_n"], float(sum(c[9] for c in pts)))


def _install() -> None:
    """Wraps the trial, its close and the hand's drive so the table contacts are recorded
    (probe only: the protocol's code is unchanged and runs as it is)."""
    import sim_harness.execution as execution
    import sim_harness.trials as trials

    if getattr(trials, "_table_probe", False):
        return
    trial, close, drive = (trials.perturbation_trial, trials.approach_and_close,
                           execution.LoadedHand.drive)

    def probed_trial(cid: int, asset: Any, command: Any, obj: int, obstacles: list[int],
                     options: Any = None, **kw: Any) -> Any:
        _STATE.update(table=obstacles[0], closing=False, touch=False, force_n=0.0)
        out = trial(cid, asset, command, obj, obstacles, options, **kw)
        _ROWS.append([out.label, float(_STATE["touch"]), _STATE["force_n"]])
        return out

    def probed_close(hand: Any, command: Any, opts: Any) -> np.ndarray:
        _STATE["closing"] = True
        try:
            return close(hand, command, opts)
        finally:
            _record_table(hand.body, hand.cid)  # after the squeeze's last step
            _STATE["closing"] = False

    def probed_drive(self: Any, T_target: np.ndarray, q_target: np.ndarray) -> None:
        if _STATE["closing"]:
            _record_table(self.body, self.cid)
        drive(self, T_target, q_target)

    trials.perturbation_trial, trials.approach_and_close = probed_trial, probed_close
    execution.LoadedHand.drive = probed_drive
    trials._table_probe = True


def _job(records: list[dict]) -> list[list[float]]:
    _install()
    _ROWS.clear()
    replay_outcomes(records)
    return list(_ROWS)


def _split(mask: np.ndarray, recorded: np.ndarray, held: np.ndarray, replays: int,
           ideal: np.ndarray, correct: np.ndarray) -> dict:
    n = int(mask.sum())
    if n == 0:
        return {"trials": 0}
    settled = (held == 0) | (held == replays)
    return {"trials": n, "positive_rate": float(recorded[mask].mean()),
            "settled_fraction": float(settled[mask].mean()),
            "ideal_3mm_accuracy": float(ideal[mask].mean()),
            "served_accuracy": float(correct[mask].mean()),
            "share_of_served_errors": float((~correct & mask).sum() / max((~correct).sum(), 1))}


def main(report_only: bool) -> None:
    records = [r for r in load_records(nb.ROOT) if r["hand"] == nb.HAND]
    groups = [[records[i] for i in idx] for idx in record_groups(records).values()]
    recorded = np.array([r["label"] for g in groups for r in g], np.float64)
    if not report_only:
        rows: list[list[float]] = []
        t0 = time.monotonic()
        with ProcessPoolExecutor(2) as pool:
            for n, out in enumerate(pool.map(_job, groups)):
                rows += out
                print(f"\r  objects {n + 1}/{len(groups)} {time.monotonic() - t0:5.0f} s",
                      end="", file=sys.stderr, flush=True)
        print(file=sys.stderr)
        OUT.write_text(json.dumps({"hand": nb.HAND, "split": nb.ROOT.name,
                                   "trials": rows}) + "\n")
    payload = json.loads(OUT.read_text())
    trials = np.array(payload["trials"])  # [N, 3]: label, touched table, max force (N)
    stored = json.loads(nb.out_path(3.0).read_text())["replays"]
    labels = np.array([stored[s] for s in sorted(stored, key=int)])[..., 0] > 0.5  # [R, N]
    held, replays = labels.sum(axis=0), len(labels)
    ideal = nb._majority_correct(labels, recorded)
    correct = (nb.served_beta() > 0.5) == (recorded > 0.5)
    touched = trials[:, 1] > 0.5
    force_n = trials[:, 2]
    result = {
        "trials": len(recorded),
        "exact_replay_repeats_recorded": float(np.mean(trials[:, 0] == recorded)),
        "touch_table_fraction": float(touched.mean()),
        "touching_max_force_n_quartiles": (np.percentile(force_n[touched], [25, 50, 75])
                                           .round(2).tolist() if touched.any() else None),
        "touch_table": _split(touched, recorded, held, replays, ideal, correct),
        "clear_of_table": _split(~touched, recorded, held, replays, ideal, correct),
        "served_accuracy": float(correct.mean()),
    }
    payload["report"] = result
    OUT.write_text(json.dumps(payload) + "\n")
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--report", action="store_true", help="report what is stored")
    main(parser.parse_args().report)
