"""The cognitive prior's parse Psi(S, l) -> (l_obj, l_part, T_H) as explicit steps over retrieved
knowledge (paper §"Grasp Functionality Inference"; DESIGN §5.5).

The retrieval backend answers every step of the structured chain of thought from the store with
rules written out below: task intent -> target object -> functional part -> grasp requirements
-> grasp types the hand can make. Deterministic, no language model, and each step names the
records it used and how sure it is. An LLM backend (`llm.py`) answers the same steps and falls
back to this one.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from services.reasoner.store import GraspExampleEntry, GraspTypeEntry, KnowledgeStore
from services.taxonomy import FEIX, type_affinity

STEP_NAMES = ("task_intent", "target_object", "functional_part", "grasp_requirements",
              "grasp_types")
# Softmax temperature over cosine similarities when examples vote: 0.05 lets a clearly closer
# example outweigh several loose ones.
VOTE_TEMPERATURE = 0.05
VOTE_TOP_K = 12
# A hand type is returned when its score is at least this share of the best one's.
TYPE_KEEP_SHARE = 0.5
MAX_TYPES = 4
# How examples are weighted for a (target, task): object similarity, whole-instruction
# similarity, same task (chosen on the validation instructions).
W_OBJECT, W_INSTRUCTION, W_TASK = 0.6, 0.3, 0.1
# Words that, just before a part name, make it the part to hold ("by the handle").
_HOLD_CUES = frozenset(["by", "at", "its", "hold", "holding", "grab", "grasp", "grip", "gripping",
                        "pick", "take", "from", "on", "around", "near"])
_TOOL_CUES = frozenset(["with", "using", "use"])  # "cut with the blade": the part that works
_STOP = frozenset(["to", "by", "and", "for", "with", "from", "of", "on", "in", "so", "please",
                   "then", "into", "onto", "at", "up", "it", "me", "that", "this", "which", "is",
                   "are"])
_DETERMINERS = frozenset(["the", "a", "an", "my", "this", "that", "your", "some", "his", "her",
                          "our", "their"])


@dataclass(frozen=True)
class HandTypes:
    """The grasp types one hand can make: its own names and their Feix numbers."""

    hand: str
    names: tuple[str, ...]
    feix_ids: tuple[int, ...]


@dataclass(frozen=True)
class Step:
    name: str
    answer: str
    evidence_ids: tuple[str, ...]
    confidence: float


@dataclass(frozen=True)
class Inference:
    target_object: str
    functional_part: str
    grasp_types: tuple[str, ...]  # the hand's type names, best first (Feix names without one)
    feix_ranking: tuple[tuple[int, float], ...]  # (Feix id, share of the vote), best first
    steps: tuple[Step, ...]
    confidence: float
    task: str


def words(text: str) -> list[str]:
    return re.findall(r"[a-z]+", text.lower().replace("'s", ""))


def stem(word: str) -> str:
    """A crude English stem, enough to match "pouring"/"poured"/"pours" to "pour"."""
    for suffix, keep in (("ing", 3), ("ied", 3), ("ies", 3), ("ed", 3), ("es", 3), ("s", 3)):
        if word.endswith(suffix) and len(word) - len(suffix) >= keep:
            base = word[: -len(suffix)]
            if suffix in ("ied", "ies"):
                return base + "y"
            if suffix in ("ing", "ed") and len(base) > 2 and base[-1] == base[-2]:
                base = base[:-1]  # "cutting" -> "cut"
            if suffix == "es" and not base.endswith(("sh", "ch", "x", "s", "z")):
                return word[:-1]  # "scissor" stays, "knives"... -> "knive"; good enough here
            return base
    return word


def stems(text: str) -> list[str]:
    return [stem(w) for w in words(text)]


# Object names that are also a modal verb, and who a modal's subject can be: "can you hand me
# the mug" names no can.
_MODAL_NAMES = frozenset(["can"])
_SUBJECTS = frozenset(["i", "you", "we", "he", "she", "they", "someone", "somebody", "anyone",
                       "anybody", "u"])
_MODAL = "<modal>"


def object_tokens(instruction: str) -> list[str]:
    """`stems` of ``instruction`` with each modal use of an object name ("can" first in the
    sentence, or beside a subject pronoun: "can you", "you can") replaced by a token no name
    matches; positions are kept."""
    words_ = stems(instruction)
    n = len(words_)
    return [_MODAL if t in _MODAL_NAMES and (
        k == 0 or (k + 1 < n and words_[k + 1] in _SUBJECTS)
        or (k > 0 and words_[k - 1] in _SUBJECTS)) else t for k, t in enumerate(words_)]


def _contains(hay: list[str], needle: list[str]) -> int:
    """Index of the first run of ``needle`` in ``hay``, or -1."""
    n = len(needle)
    for i in range(len(hay) - n + 1):
        if hay[i:i + n] == needle:
            return i
    return -1


@cache
def task_vocabulary() -> dict[str, tuple[str, ...]]:
    path = Path(__file__).with_name("knowledge") / "tasks.json"
    return {t: tuple(v) for t, v in json.loads(path.read_text())["tasks"].items()}


def _softmax_weights(sims: np.ndarray) -> np.ndarray:
    z = np.exp((sims - sims.max()) / VOTE_TEMPERATURE)
    return z / z.sum()


@dataclass(frozen=True)
class _Examples:
    ids: tuple[str, ...]
    entries: tuple[GraspExampleEntry, ...]
    text_vectors: np.ndarray


def _examples(store: KnowledgeStore) -> _Examples:
    snap = store.snapshot
    rows = snap.indices("grasp_example")
    entries = tuple(snap.records[i].entry for i in rows)
    return _Examples(tuple(snap.records[i].id for i in rows), entries,  # type: ignore[arg-type]
                     snap.text_vectors[rows])


# Tasks that say only that the object is taken: another task named beside one of them is the
# purpose ("pick up the ball and throw it" is a throw).
GENERIC_TASKS = frozenset(["pick up", "pick", "hold", "place", "move", "lift"])


def _task_intent(instruction: str, ex: _Examples, store: KnowledgeStore,
                 instruction_vec: np.ndarray, object_span: frozenset[int],
                 ) -> tuple[str, Step]:
    """Tasks whose words the instruction contains, ranked: not a word of an object's name
    ("hand me the hammer" is a handover, not hammering), not generic, longest phrase, then the
    vote of the most similar examples. With no task named, that vote alone decides."""
    tokens = object_tokens(instruction)
    vocab = task_vocabulary()
    sims = ex.text_vectors @ instruction_vec
    top = np.argsort(-sims, kind="stable")[:VOTE_TOP_K]
    weights = _softmax_weights(sims[top])
    votes: dict[str, float] = {}
    for i, w in zip(top, weights, strict=True):
        votes[ex.entries[i].task] = votes.get(ex.entries[i].task, 0.0) + float(w)
    named: dict[str, tuple[bool, bool, int, float]] = {}
    for task in sorted({e.task for e in ex.entries} | set(vocab)):
        for phrase in (task, *vocab.get(task, ())):
            needle = stems(phrase)
            at = _contains(tokens, needle) if needle else -1
            if at < 0:
                continue
            in_object = all(k in object_span for k in range(at, at + len(needle)))
            key = (not in_object, task not in GENERIC_TASKS, len(needle), votes.get(task, 0.0))
            named[task] = max(named.get(task, key), key)
    if named:
        task = max(named, key=lambda t: named[t])
        evidence = tuple(ex.ids[i] for i in top if ex.entries[i].task == task)[:3]
        return task, Step("task_intent", task, evidence, 0.9 if named[task][0] else 0.6)
    task = max(votes, key=lambda t: votes[t])
    evidence = tuple(ex.ids[i] for i in top if ex.entries[i].task == task)[:3]
    return task, Step("task_intent", task, evidence, round(votes[task], 3))


def _mention_at(phrase: str, tokens: list[str]) -> int:
    """Token index where ``phrase`` (or its head noun) is named, or -1."""
    needle = stems(phrase)
    if not needle:
        return -1
    at = _contains(tokens, needle)
    if at < 0 and needle[-1] in tokens:
        at = tokens.index(needle[-1])
    return at


def _object_phrase(instruction: str, parts: frozenset[str]) -> str:
    """The noun phrase after the first determiner, without part words ("the mug handle" ->
    "mug"); "" when there is none."""
    ws = words(instruction)
    for i, w in enumerate(ws):
        if w not in _DETERMINERS:
            continue
        phrase: list[str] = []
        for nxt in ws[i + 1:i + 4]:
            if nxt in _STOP or nxt in _DETERMINERS or stem(nxt) in parts:
                break
            phrase.append(nxt)
        if phrase:
            return " ".join(phrase)
    return ""


def _instruction_weights(ex: _Examples, instruction_vec: np.ndarray,
                         ) -> tuple[np.ndarray, np.ndarray]:
    sims = ex.text_vectors @ instruction_vec
    top = np.argsort(-sims, kind="stable")[:VOTE_TOP_K]
    return top, _softmax_weights(sims[top])


def _target_object(instruction: str, task: str, candidates: Sequence[str], ex: _Examples,
                   store: KnowledgeStore, instruction_vec: np.ndarray,
                   parts: frozenset[str]) -> tuple[str, Step]:
    """A candidate the instruction names (the first named: the verb's object comes before
    places and tools, "pour the milk from the mug into the pan"); else the candidate most like
    the objects of the examples most like the instruction and of the inferred task."""
    tokens = object_tokens(instruction)
    # Known object names in the instruction, by the same rule; a part name ("lid") only when
    # nothing else is named, longer names first at the same place ("kitchen knife").
    named = [(o, at) for o in sorted({e.object for e in ex.entries})
             if (at := _contains(tokens, stems(o))) >= 0]
    hit = ""
    if named:
        def rank(item: tuple[str, int]) -> tuple[bool, bool, int, int]:
            o, at = item
            return (stem(o) in parts, not any(t in _TOOL_CUES for t in tokens[max(0, at - 2):at]),
                    at, -len(stems(o)))
        hit = min(named, key=rank)[0]
    if candidates:
        cands = [" ".join(c.split()).lower() for c in candidates]
        at = np.array([_mention_at(c, tokens) for c in cands])
        if (at >= 0).any():
            # A tool named with "with"/"using" is what the hand takes ("scrape the pan with
            # the spatula"); otherwise the first named.
            as_tool = [k for k in np.flatnonzero(at >= 0)
                       if any(t in _TOOL_CUES for t in tokens[max(0, at[k] - 2):at[k]])]
            k = as_tool[0] if as_tool else int(np.flatnonzero(at >= 0)[np.argmin(at[at >= 0])])
            return cands[k], Step("target_object", cands[k], (), 0.95)
        vecs = store.embed_query(cands)
        top, weights = _instruction_weights(ex, instruction_vec)
        objs = store.embed([ex.entries[i].object for i in top])
        like_examples = (vecs @ objs.T) @ weights  # [C]
        task_rows = [i for i, e in enumerate(ex.entries) if e.task == task]
        afford = ((vecs @ store.embed([ex.entries[i].object for i in task_rows]).T).max(axis=1)
                  if task_rows else np.zeros(len(cands)))
        score = like_examples + 0.5 * afford + 0.5 * (vecs @ instruction_vec)
        k = int(np.argmax(score))
        ranked = np.sort(score)
        margin = float(ranked[-1] - ranked[-2]) if len(score) > 1 else 1.0
        evidence = (ex.ids[top[int(np.argmax(objs @ vecs[k]))]],)
        return cands[k], Step("target_object", cands[k], evidence,
                              round(float(np.clip(0.4 + 2 * margin, 0.0, 0.85)), 3))
    phrase = hit or _object_phrase(instruction, parts)
    if phrase:
        return phrase, Step("target_object", phrase, (), 0.9 if hit else 0.7)
    # Nothing named: the object of the examples the instruction is most like.
    top, _ = _instruction_weights(ex, instruction_vec)
    i = int(top[0])
    return ex.entries[i].object, Step("target_object", ex.entries[i].object, (ex.ids[i],), 0.3)


def _explicit_part(instruction: str, target: str, parts: frozenset[str]) -> str:
    """A part the instruction names as the one to take ("by the handle", "lift the lid off",
    "the lid is stuck"); not one named as the tool ("with the blade") or within the object's
    own name."""
    ws = words(instruction)
    own = set(stems(target))
    for i, w in enumerate(ws):
        if stem(w) not in parts or stem(w) in own:
            continue
        if any(b in _TOOL_CUES for b in ws[max(0, i - 3):i]):
            continue
        return stem(w)
    return ""


def _example_weights(obj_vec: np.ndarray, task: str, instruction_vec: np.ndarray,
                     ex: _Examples, store: KnowledgeStore) -> tuple[np.ndarray, np.ndarray]:
    """Top examples for (object, task) and their vote weights: the object's similarity counts
    most, then the whole instruction's, then the same task."""
    objs = store.embed([e.object for e in ex.entries])
    same_task = np.array([e.task == task for e in ex.entries], np.float64)
    sim = (W_OBJECT * (objs @ obj_vec) + W_INSTRUCTION * (ex.text_vectors @ instruction_vec)
           + W_TASK * same_task)
    top = np.argsort(-sim, kind="stable")[:VOTE_TOP_K]
    return top, _softmax_weights(sim[top])


def _rank_for_hand(votes: dict[int, float], hand: HandTypes | None) -> tuple[str, ...]:
    if hand is None:
        return tuple(FEIX[f].name for f, _ in sorted(votes.items(), key=lambda kv: -kv[1]))
    if not hand.names:
        return ()
    score = np.array([max((v * type_affinity(f, h) for f, v in votes.items()), default=0.0)
                      for h in hand.feix_ids])
    order = np.argsort(-score, kind="stable")
    keep = [i for i in order if score[i] >= TYPE_KEEP_SHARE * score[order[0]]][:MAX_TYPES]
    return tuple(hand.names[i] for i in keep)


def infer_retrieval(instruction: str, store: KnowledgeStore, hand: HandTypes | None = None,
                    object_candidates: Sequence[str] = ()) -> Inference:
    """Every step answered from retrieved records (module docstring)."""
    ex = _examples(store)
    if not ex.entries:
        raise ValueError("the knowledge store holds no grasp examples")
    parts = frozenset(stem(e.functional_part) for e in ex.entries)
    tokens = object_tokens(instruction)
    object_span = frozenset(  # token positions where an object is named
        k for o in {*object_candidates, *(e.object for e in ex.entries)}
        if (at := _contains(tokens, stems(o))) >= 0 for k in range(at, at + len(stems(o))))
    instruction_vec = store.embed_query([instruction])[0]
    task, s_task = _task_intent(instruction, ex, store, instruction_vec, object_span)
    target, s_obj = _target_object(instruction, task, object_candidates, ex, store,
                                   instruction_vec, parts)

    top, weights = _example_weights(store.embed_query([target])[0], task, instruction_vec, ex,
                                    store)
    explicit = _explicit_part(instruction, target, parts)
    part_votes: dict[str, float] = {}
    for i, w in zip(top, weights, strict=True):
        p = ex.entries[i].functional_part
        part_votes[p] = part_votes.get(p, 0.0) + float(w)
    part = explicit or max(part_votes, key=lambda p: part_votes[p])
    part_ids = tuple(ex.ids[i] for i in top if ex.entries[i].functional_part == part)[:3]
    s_part = Step("functional_part", part, part_ids,
                  0.95 if explicit else round(part_votes[part], 3))

    # Grasp types: the examples that hold the chosen part vote; if none does, all top ones.
    agree = [(i, w) for i, w in zip(top, weights, strict=True)
             if ex.entries[i].functional_part == part] or list(zip(top, weights, strict=True))
    feix_votes: dict[int, float] = {}
    for i, w in agree:
        f = ex.entries[i].feix_id
        feix_votes[f] = feix_votes.get(f, 0.0) + float(w)
    total = sum(feix_votes.values())
    ranking = tuple(sorted(((f, v / total) for f, v in feix_votes.items()),
                           key=lambda kv: -kv[1]))
    best_feix = ranking[0][0]
    type_record = store.get(f"type/{best_feix}")
    t = FEIX[best_feix]
    constraint = (type_record.entry.contact_constraints
                  if type_record and isinstance(type_record.entry, GraspTypeEntry) else "")
    requirement = (f"{t.grasp_class.lower()} grasp with {t.opposition.lower()} opposition on the "
                   f"{part} ({t.name}): {constraint}")
    s_req = Step("grasp_requirements", requirement,
                 ((f"type/{best_feix}",) if type_record else ())
                 + tuple(ex.ids[i] for i, _ in agree[:2]), round(ranking[0][1], 3))
    names = _rank_for_hand(dict(ranking), hand)
    if hand is not None and names:
        chosen = hand.feix_ids[hand.names.index(names[0])]
        fit = max(v * type_affinity(f, chosen) for f, v in ranking)
        s_types = Step("grasp_types", ", ".join(names),
                       tuple(f"type/{f}" for f, _ in ranking[:2]), round(fit, 3))
    else:
        s_types = Step("grasp_types", ", ".join(names) or "(the hand has no grasp types)",
                       tuple(f"type/{f}" for f, _ in ranking[:2]),
                       round(ranking[0][1], 3) if names else 0.0)
    steps = (s_task, s_obj, s_part, s_req, s_types)
    confidence = float(min(s.confidence for s in (s_obj, s_part, s_types)))
    return Inference(target, part, names, ranking, steps, round(confidence, 3), task)
