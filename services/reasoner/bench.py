"""`adavlg bench functionality`: the paper's Table 2 on our instruction sets.

Per split: target-object, functional-part and grasp-type accuracy of the reasoner against
annotated instructions (`sim_harness/instructions/functionality_<split>.json`, written by an
annotator who did not see the knowledge base), overall (Feix type) and per hand (the first type
returned for the hand is one of the acceptable Feix types; items whose acceptable types the
hand cannot make at all are not counted for it). The baseline `nearest_example` is retrieval
without the stepwise reasoning: the part and type of the single most similar example.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from services.reasoner.core import HandTypes, Inference, infer_retrieval, stems
from services.reasoner.store import GraspExampleEntry, KnowledgeStore

INSTRUCTIONS_DIR = Path(__file__).resolve().parents[2] / "sim_harness" / "instructions"
SPLIT_FILES = {"validation": "functionality_validation.json",
               "heldout": "functionality_held_out.json"}

Answer = Callable[[str, HandTypes | None, Sequence[str]], Inference]


def load_items(split: str) -> list[dict[str, Any]]:
    if split not in SPLIT_FILES:
        raise ValueError(f"split '{split}': one of {', '.join(SPLIT_FILES)}")
    doc = json.loads((INSTRUCTIONS_DIR / SPLIT_FILES[split]).read_text())
    return list(doc["items"])


def nearest_example(store: KnowledgeStore) -> Answer:
    """Baseline: the one grasp example most similar to the instruction decides part and type;
    the target is the candidate the instruction names, else the one most like that example's
    object."""
    def answer(instruction: str, hand: HandTypes | None, candidates: Sequence[str]) -> Inference:
        record, _ = store.search(instruction, "grasp_example", top_k=1)[0]
        e = record.entry
        assert isinstance(e, GraspExampleEntry)
        target = e.object
        if candidates:
            tokens = stems(instruction)
            named = [c for c in candidates if stems(c) and stems(c)[-1] in tokens]
            if named:
                target = named[0]
            else:
                sims = (store.embed_query([c.lower() for c in candidates])
                        @ store.embed([e.object])[0])
                target = candidates[int(np.argmax(sims))].lower()
        types: tuple[str, ...] = (e.grasp_type,)
        if hand is not None:
            from services.taxonomy import type_affinity
            score = [type_affinity(e.feix_id, f) for f in hand.feix_ids]
            types = (hand.names[int(np.argmax(score))],) if hand.names else ()
        return Inference(target, e.functional_part, types, ((e.feix_id, 1.0),), (), 0.0, e.task)
    return answer


def evaluate(items: Sequence[dict[str, Any]], answer: Answer,
             hands: Sequence[HandTypes]) -> dict[str, Any]:
    """Accuracies over ``items`` (module docstring), with the per-item answers."""
    rows, hand_hits = [], {h.hand: [0, 0] for h in hands}
    times = []
    for item in items:
        start = time.perf_counter()
        free = answer(item["instruction"], None, item["object_candidates"])
        times.append(time.perf_counter() - start)
        ok_types = set(item["grasp_feix_ids"])
        row = {"id": item["id"], "object": free.target_object, "part": free.functional_part,
               "feix": free.feix_ranking[0][0] if free.feix_ranking else 0,
               "object_ok": free.target_object == item["object"].lower(),
               "part_ok": free.functional_part == item["functional_part"],
               "type_ok": bool(free.feix_ranking) and free.feix_ranking[0][0] in ok_types}
        for hand in hands:
            if not ok_types & set(hand.feix_ids):
                continue
            got = answer(item["instruction"], hand, item["object_candidates"])
            first = got.grasp_types[0] if got.grasp_types else ""
            hit = first in hand.names and hand.feix_ids[hand.names.index(first)] in ok_types
            hand_hits[hand.hand][0] += int(hit)
            hand_hits[hand.hand][1] += 1
            row[f"{hand.hand}_type"] = first
        rows.append(row)
    n = len(rows)
    return {
        "items": n,
        "object_accuracy": sum(r["object_ok"] for r in rows) / n,
        "part_accuracy": sum(r["part_ok"] for r in rows) / n,
        "type_accuracy": sum(r["type_ok"] for r in rows) / n,
        "hand_type_accuracy": {h: (hit / count if count else None) for h, (hit, count)
                               in hand_hits.items()},
        "hand_items": {h: count for h, (_, count) in hand_hits.items()},
        "ms_per_instruction_p50": float(np.median(times) * 1e3),
        "answers": rows,
    }


def markdown(result: dict[str, Any]) -> str:
    hands = result["hands"]
    lines = [
        "# Grasp functionality inference (paper Table 2)", "",
        f"`{result['command']}` at commit `{result['commit'][:12]}`; embedder "
        f"`{result['embedder']}`; {result['knowledge_records']} knowledge records. Per hand: "
        "the first grasp type returned for the hand is acceptable (items the hand can serve).",
        "",
        "| split | model | items | object | functional part | grasp type (Feix) | "
        + " | ".join(f"{h} type (items)" for h in hands) + " | ms / instruction |",
        "|---|---|---|---|---|---|" + "---|" * len(hands) + "---|"]
    for r in result["rows"]:
        per_hand = " | ".join(
            f"{r['hand_type_accuracy'][h]:.1%} ({r['hand_items'][h]})"
            if r["hand_type_accuracy"][h] is not None else "- (0)" for h in hands)
        lines.append(f"| {r['split']} | {r['model']} | {r['items']} | {r['object_accuracy']:.1%}"
                     f" | {r['part_accuracy']:.1%} | {r['type_accuracy']:.1%} | {per_hand} | "
                     f"{r['ms_per_instruction_p50']:.1f} |")
    lines += ["", "Paper (125 instructions, Seed-1.8 with RAG + CoT): functional part 0.94, grasp "
              "type 0.87; base LLM 0.82 / 0.63.", ""]
    return "\n".join(lines)


def plot(result: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = result["rows"]
    metrics = [("object_accuracy", "object"), ("part_accuracy", "part"),
               ("type_accuracy", "grasp type")]
    fig, ax = plt.subplots(figsize=(8, 3.6))
    width = 0.8 / len(rows)
    x = np.arange(len(metrics))
    for k, r in enumerate(rows):
        vals = [r[m] for m, _ in metrics]
        bars = ax.bar(x + k * width, vals, width, label=f"{r['split']} / {r['model']}")
        ax.bar_label(bars, labels=[f"{v:.0%}" for v in vals], fontsize=7)
    ax.axhline(0.94, color="grey", ls=":", lw=1)
    ax.axhline(0.87, color="grey", ls="--", lw=1)
    ax.set_xticks(x + width * (len(rows) - 1) / 2, [name for _, name in metrics])
    ax.set_ylim(0, 1.08)
    ax.set_ylabel("accuracy")
    ax.set_title("Grasp functionality inference (dotted: paper part 0.94, dashed: type 0.87)",
                 fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run_functionality_bench(splits: Sequence[str], hand_names: Sequence[str],
                            store_path: str | None = None) -> dict[str, Any]:
    from services.embedding import default_embedder
    from services.reasoner.server import hand_types

    embedder = default_embedder()
    store = KnowledgeStore(embedder, store_path)
    hands = [hand_types(h) for h in hand_names]
    models: dict[str, Answer] = {
        "retrieval": lambda i, h, c: infer_retrieval(i, store, h, c),
        "nearest_example": nearest_example(store)}
    rows = []
    for split in splits:
        items = load_items(split)
        for name, answer in models.items():
            print(f"functionality: {split} / {name}: {len(items)} instructions", flush=True)
            rows.append({"split": split, "model": name, **evaluate(items, answer, hands)})
    return {"embedder": embedder.name, "knowledge_records": len(store),
            "hands": list(hand_names), "rows": rows}
