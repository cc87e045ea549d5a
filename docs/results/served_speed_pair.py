"""Two decision models' speed as served, taking turns pass by pass in one process so that the
VM's drift hits both alike (contacts_32.md, "K32 served"): `bench scorer`'s 24 held-out
requests, one torch thread per request, 2 requests in flight (how ScorerService runs on the
2 cores). Speed only; nothing here is chosen on held-out figures.

    python docs/results/served_speed_pair.py [rounds]   (default 5; writes served_speed_pair.json)
"""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path

from services.scorer.bench import service_requests, throughput
from services.scorer.model import load_model

MODELS = Path("data/scorer/models")
PAIR = {"H": MODELS / "experiments/crease/H.pt", "K32": MODELS / "experiments/contacts/K32.pt"}


def main(rounds: int = 5) -> None:
    jobs = service_requests(Path("data/scorer/v2/heldout"))
    models = {name: load_model(path) for name, path in PAIR.items()}
    rates: dict[str, list[float]] = {name: [] for name in models}
    for r in range(rounds):
        for name, model in models.items():
            served = throughput(model, jobs, threads=1, concurrency=2)
            rates[name].append(served["candidates_per_s"])
        passes = "  ".join(f"{n} {v[-1]:,.0f}/s" for n, v in rates.items())
        print(f"round {r + 1}/{rounds}  {passes}", flush=True)
    ratio = [k / h for k, h in zip(rates["K32"], rates["H"], strict=True)]
    out = {"requests": len(jobs), "candidates": sum(len(j[1]) for j in jobs),
           "weights": {n: str(p) for n, p in PAIR.items()},
           "candidates_per_s_runs": rates,
           "median_candidates_per_s": {n: statistics.median(v) for n, v in rates.items()},
           "K32_over_H_per_round": ratio}
    Path(__file__).with_suffix(".json").write_text(json.dumps(out, indent=2) + "\n")
    print(f"K32 / H per round: {', '.join(f'{x:.2f}' for x in ratio)}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
