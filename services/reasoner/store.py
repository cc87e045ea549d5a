"""The RAG store: grasp-taxonomy and grasp-example records with exact cosine search.

Built-in records come from the JSON files in `knowledge/` (read-only, versioned with the code);
records a client adds persist in SQLite and survive restarts. Embeddings are cached in the same
file by (embedder name, text), so a restart re-embeds nothing it has seen. Search is a dense
matrix product over at most MAX_RECORDS rows: exact, and under a millisecond at this size.
"""

from __future__ import annotations

import json
import sqlite3
import threading
import uuid
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from adavlg.codecs import InvalidArgumentError
from services.embedding import TextEmbedder
from services.taxonomy import FEIX, feix_id_of

KNOWLEDGE_DIR = Path(__file__).with_name("knowledge")
MAX_RECORDS = 100_000
MAX_TEXT_CHARS = 2_000
MAX_LIST_ITEMS = 64
SCHEMA_VERSION = 1

Kind = Literal["grasp_type", "grasp_example"]


@dataclass(frozen=True)
class GraspTypeEntry:
    name: str  # Feix name ("Medium Wrap"), or a hand-specific type's own name
    feix_id: int  # 1..33, 0 = outside the taxonomy
    functional_intent: str = ""
    active_fingers: tuple[str, ...] = ()
    contact_constraints: str = ""
    use_cases: tuple[str, ...] = ()

    kind: Kind = field(default="grasp_type", init=False)

    def text(self) -> str:
        return (f"{self.name} grasp: {self.functional_intent}. Fingers: "
                f"{', '.join(self.active_fingers)}. Contacts: {self.contact_constraints}. "
                f"Used for: {', '.join(self.use_cases)}.")


@dataclass(frozen=True)
class GraspExampleEntry:
    object: str
    task: str
    functional_part: str
    grasp_type: str  # Feix name, canonical spelling
    reason: str = ""

    kind: Kind = field(default="grasp_example", init=False)

    @property
    def feix_id(self) -> int:
        return feix_id_of(self.grasp_type) or 0

    def text(self) -> str:
        return (f"{self.task} with the {self.object}: hold the {self.functional_part} with a "
                f"{self.grasp_type} grasp, {self.reason}")


Entry = GraspTypeEntry | GraspExampleEntry


@dataclass(frozen=True)
class KnowledgeRecord:
    id: str
    entry: Entry
    builtin: bool

    @property
    def kind(self) -> Kind:
        return self.entry.kind


def clean_text(text: str, where: str, required: bool = True,
               max_chars: int = MAX_TEXT_CHARS) -> str:
    """``text`` with whitespace runs collapsed; InvalidArgumentError naming ``where`` when it is
    empty (and ``required``) or longer than ``max_chars``."""
    text = " ".join(str(text).split())
    if required and not text:
        raise InvalidArgumentError.single(where, "must not be empty")
    if len(text) > max_chars:
        raise InvalidArgumentError.single(where, f"longer than {max_chars} characters")
    return text


def _clean_list(items: Iterable[str], where: str) -> tuple[str, ...]:
    items = list(items)
    if len(items) > MAX_LIST_ITEMS:
        raise InvalidArgumentError.single(where, f"more than {MAX_LIST_ITEMS} items")
    return tuple(clean_text(s, f"{where}[{i}]") for i, s in enumerate(items))


def checked_entry(entry: Entry, where: str) -> Entry:
    """The entry with whitespace normalised and names canonical; InvalidArgumentError naming
    the field (``where`` + ".object", ...) for anything a client must fix."""
    if isinstance(entry, GraspExampleEntry):
        feix = feix_id_of(entry.grasp_type)
        if feix is None:
            raise InvalidArgumentError.single(
                f"{where}.grasp_type", f"'{entry.grasp_type}' is not a Feix grasp type (a name "
                "such as 'Medium Wrap' or 'Ring', or its number 1-33)")
        return GraspExampleEntry(
            object=clean_text(entry.object, f"{where}.object").lower(),
            task=clean_text(entry.task, f"{where}.task").lower(),
            functional_part=clean_text(entry.functional_part, f"{where}.functional_part").lower(),
            grasp_type=FEIX[feix].name,
            reason=clean_text(entry.reason, f"{where}.reason", required=False))
    if not 0 <= entry.feix_id <= 33:
        raise InvalidArgumentError.single(
            f"{where}.feix_id", f"{entry.feix_id}: must be 1-33, or 0 outside the taxonomy")
    name = clean_text(entry.name, f"{where}.name")
    if entry.feix_id and feix_id_of(name) not in (None, entry.feix_id):
        raise InvalidArgumentError.single(
            f"{where}.name", f"'{name}' is Feix type {feix_id_of(name)}, not {entry.feix_id}")
    return GraspTypeEntry(
        name=FEIX[entry.feix_id].name if entry.feix_id else name, feix_id=entry.feix_id,
        functional_intent=clean_text(entry.functional_intent, f"{where}.functional_intent"),
        active_fingers=_clean_list(entry.active_fingers, f"{where}.active_fingers"),
        contact_constraints=clean_text(entry.contact_constraints, f"{where}.contact_constraints",
                                   required=False),
        use_cases=_clean_list(entry.use_cases, f"{where}.use_cases"))


def builtin_records() -> list[KnowledgeRecord]:
    """The shipped taxonomy (33 types) and grasp examples, with stable ids."""
    types = json.loads((KNOWLEDGE_DIR / "grasp_types.json").read_text())["records"]
    out = [KnowledgeRecord(
        f"type/{r['feix_id']}", checked_entry(GraspTypeEntry(
            name=FEIX[r["feix_id"]].name, feix_id=r["feix_id"],
            functional_intent=r["functional_intent"],
            active_fingers=tuple(r["active_fingers"]),
            contact_constraints=r["contact_constraints"],
            use_cases=tuple(r["use_cases"])), f"grasp_types.json[{i}]"), True)
        for i, r in enumerate(types)]
    examples = json.loads((KNOWLEDGE_DIR / "grasp_examples.json").read_text())["records"]
    for i, (obj, task, part, grasp_type, reason) in enumerate(examples):
        entry = checked_entry(GraspExampleEntry(obj, task, part, grasp_type, reason),
                              f"grasp_examples.json[{i}]")
        out.append(KnowledgeRecord(f"example/{i + 1:03d}", entry, True))
    return out


def _entry_to_json(entry: Entry) -> str:
    body = {k: (list(v) if isinstance(v, tuple) else v) for k, v in entry.__dict__.items()
            if k != "kind"}
    return json.dumps({"kind": entry.kind, **body}, sort_keys=True)


def _entry_from_json(text: str) -> Entry:
    body = json.loads(text)
    kind = body.pop("kind")
    if kind == "grasp_type":
        body["active_fingers"] = tuple(body["active_fingers"])
        body["use_cases"] = tuple(body["use_cases"])
        return GraspTypeEntry(**body)
    return GraspExampleEntry(**body)


@dataclass(frozen=True)
class Snapshot:
    """An immutable view of the store: searches read one while adds build the next."""

    records: tuple[KnowledgeRecord, ...]
    text_vectors: np.ndarray  # float32 [N, D], unit rows
    kinds: np.ndarray  # [N] 0 = grasp_type, 1 = grasp_example

    def indices(self, kind: Kind | None) -> np.ndarray:
        if kind is None:
            return np.arange(len(self.records))
        return np.flatnonzero(self.kinds == (0 if kind == "grasp_type" else 1))


class KnowledgeStore:
    """Records + embeddings; ``path`` None keeps added records in memory only."""

    def __init__(self, embedder: TextEmbedder, path: str | Path | None = None,
                 max_records: int = MAX_RECORDS) -> None:
        self.embedder = embedder
        self.max_records = max_records
        self._lock = threading.Lock()  # one writer at a time
        self._db_lock = threading.Lock()  # one SQLite connection, used from worker threads
        self._memory: dict[str, np.ndarray] = {}
        self._db: sqlite3.Connection | None = None
        if path:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            self._db = sqlite3.connect(str(path), check_same_thread=False, isolation_level=None)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._create_schema()
        builtin = builtin_records()
        self._builtin_ids = {r.id for r in builtin}
        self._snapshot = self._build(builtin + self._load_added())

    # -- persistence -------------------------------------------------------------------------
    def _create_schema(self) -> None:
        assert self._db is not None
        with self._db:
            self._db.execute("BEGIN")
            self._db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            row = self._db.execute("SELECT value FROM meta WHERE key='schema'").fetchone()
            if row is not None and int(row[0]) != SCHEMA_VERSION:
                raise RuntimeError(f"knowledge store schema {row[0]}, this release reads "
                                   f"{SCHEMA_VERSION}")
            self._db.execute("INSERT OR IGNORE INTO meta VALUES ('schema', ?)",
                             (str(SCHEMA_VERSION),))
            self._db.execute("CREATE TABLE IF NOT EXISTS records (id TEXT PRIMARY KEY, "
                             "body TEXT NOT NULL, seq INTEGER NOT NULL)")
            self._db.execute("CREATE TABLE IF NOT EXISTS embeddings (model TEXT, text TEXT, "
                             "vector BLOB NOT NULL, PRIMARY KEY (model, text))")

    def _load_added(self) -> list[KnowledgeRecord]:
        if self._db is None:
            return []
        rows = self._db.execute("SELECT id, body FROM records ORDER BY seq").fetchall()
        return [KnowledgeRecord(i, _entry_from_json(b), False) for i, b in rows]

    def embed_query(self, texts: Sequence[str]) -> np.ndarray:
        """Unit vectors of texts a client sent (instructions, queries, object names): from the
        cache where it has them, never added to it, so the cache holds only knowledge."""
        return self.embed(texts, keep=False)

    def embed(self, texts: Sequence[str], keep: bool = True) -> np.ndarray:
        """Unit vectors of ``texts``, from the cache where it has them; ``keep``: cache (and
        persist) the ones it had not."""
        missing = sorted({t for t in texts if t not in self._memory})
        if missing and self._db is not None:
            with self._db_lock:
                for lo in range(0, len(missing), 500):
                    chunk = missing[lo:lo + 500]
                    marks = ",".join("?" * len(chunk))
                    for text, blob in self._db.execute(
                            "SELECT text, vector FROM embeddings WHERE model=? AND text IN "
                            f"({marks})", (self.embedder.name, *chunk)):
                        self._memory[text] = np.frombuffer(blob, np.float32)
            missing = [t for t in missing if t not in self._memory]
        fresh: dict[str, np.ndarray] = {}
        if missing:
            vectors = self.embedder.encode(missing)
            fresh = dict(zip(missing, vectors, strict=True))
            if keep:
                self._memory.update(fresh)
            if keep and self._db is not None:
                with self._db_lock, self._db:
                    self._db.execute("BEGIN")
                    self._db.executemany("INSERT OR REPLACE INTO embeddings VALUES (?, ?, ?)",
                                         [(self.embedder.name, t, v.tobytes())
                                          for t, v in zip(missing, vectors, strict=True)])
        if not texts:
            return np.zeros((0, 0), np.float32)
        return np.stack([self._memory[t] if t in self._memory else fresh[t] for t in texts])

    def _build(self, records: list[KnowledgeRecord]) -> Snapshot:
        vectors = self.embed([r.entry.text() for r in records])
        kinds = np.array([0 if r.kind == "grasp_type" else 1 for r in records], np.int8)
        return Snapshot(tuple(records), vectors, kinds)

    # -- reads -------------------------------------------------------------------------------
    @property
    def snapshot(self) -> Snapshot:
        return self._snapshot

    def __len__(self) -> int:
        return len(self._snapshot.records)

    def get(self, record_id: str) -> KnowledgeRecord | None:
        return next((r for r in self._snapshot.records if r.id == record_id), None)

    def search(self, query: str, kind: Kind | None = None,
               top_k: int = 5) -> list[tuple[KnowledgeRecord, float]]:
        """The ``top_k`` records most similar to ``query`` (cosine), best first."""
        snap = self._snapshot
        rows = snap.indices(kind)
        if not len(rows) or top_k <= 0:
            return []
        sims = snap.text_vectors[rows] @ self.embed_query([query])[0]
        order = np.argsort(-sims, kind="stable")[:top_k]
        return [(snap.records[rows[i]], float(sims[i])) for i in order]

    # -- writes ------------------------------------------------------------------------------
    def add(self, items: Sequence[tuple[str, Entry]]) -> list[str]:
        """Add or replace client records (id "" = a new id). All or nothing: one bad record
        rejects the call with its field named, and nothing is stored."""
        checked: list[KnowledgeRecord] = []
        seen: set[str] = set()
        for i, (record_id, entry) in enumerate(items):
            where = f"records[{i}]"
            record_id = record_id.strip()
            if record_id in self._builtin_ids:
                raise InvalidArgumentError.single(f"{where}.id", f"'{record_id}' is a built-in "
                                                  "record, which cannot be replaced")
            if len(record_id) > 128:
                raise InvalidArgumentError.single(f"{where}.id", "longer than 128 characters")
            if record_id in seen:
                raise InvalidArgumentError.single(f"{where}.id",
                                                  f"'{record_id}' appears twice in this call")
            kind_field = "grasp_type" if isinstance(entry, GraspTypeEntry) else "grasp_example"
            entry = checked_entry(entry, f"{where}.{kind_field}")
            record_id = record_id or f"user/{uuid.uuid4().hex[:16]}"
            seen.add(record_id)
            checked.append(KnowledgeRecord(record_id, entry, False))
        with self._lock:
            current = {r.id: r for r in self._snapshot.records}
            new = [r for r in checked if r.id not in current]
            if len(current) + len(new) > self.max_records:
                raise InvalidArgumentError.single(
                    "records", f"the store holds {len(current)} of at most {self.max_records} "
                    f"records; {len(new)} more do not fit")
            merged = {**current, **{r.id: r for r in checked}}
            snapshot = self._build(list(merged.values()))  # embeds before anything is written
            if self._db is not None:
                with self._db_lock, self._db:
                    self._db.execute("BEGIN")
                    seq = self._db.execute(
                        "SELECT COALESCE(MAX(seq), 0) FROM records").fetchone()[0]
                    self._db.executemany(
                        "INSERT INTO records VALUES (?, ?, ?) ON CONFLICT(id) DO UPDATE SET "
                        "body=excluded.body",
                        [(r.id, _entry_to_json(r.entry), seq + k + 1)
                         for k, r in enumerate(checked)])
            self._snapshot = snapshot
        return [r.id for r in checked]

    def close(self) -> None:
        if self._db is not None:
            self._db.close()
            self._db = None
