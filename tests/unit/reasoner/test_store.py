"""The knowledge store: built-ins, search, persistence and what a client may add."""

from __future__ import annotations

from pathlib import Path

import pytest

from adavlg.codecs import InvalidArgumentError
from services.reasoner.store import (
    GraspExampleEntry,
    GraspTypeEntry,
    KnowledgeStore,
    builtin_records,
)
from services.taxonomy import FEIX


def _example(obj: str = "soldering iron", grasp_type: str = "Writing Tripod") -> GraspExampleEntry:
    return GraspExampleEntry(obj, "solder", "handle", grasp_type, "held like a pen")


def test_builtins_cover_the_whole_taxonomy_with_valid_examples() -> None:
    records = builtin_records()
    types = [r for r in records if r.kind == "grasp_type"]
    assert sorted(r.entry.feix_id for r in types) == sorted(FEIX)
    examples = [r for r in records if r.kind == "grasp_example"]
    assert len(examples) >= 100
    assert all(r.entry.feix_id in FEIX for r in examples)  # every type name resolved
    assert len({r.id for r in records}) == len(records)


def test_minilm_search_finds_the_relevant_record(minilm_store: KnowledgeStore) -> None:
    hits = minilm_store.search("grasp the mug to pour water", "grasp_example", top_k=3)
    assert hits[0][0].entry.object == "mug"
    assert [s for _, s in hits] == sorted((s for _, s in hits), reverse=True)
    ring = minilm_store.search("hook a finger through a cup handle", "grasp_type", top_k=2)
    assert "type/31" in [r.id for r, _ in ring]


def test_added_records_survive_a_restart_and_embeddings_are_cached(
        tmp_path: Path, hashing_embedder) -> None:
    path = tmp_path / "k.sqlite3"
    store = KnowledgeStore(hashing_embedder, path)
    base = len(store)
    ids = store.add([("", _example()), ("my/iron", _example("hot glue gun", "Distal Type"))])
    assert ids[0].startswith("user/") and ids[1] == "my/iron"
    assert len(store) == base + 2
    store.close()
    calls = hashing_embedder.calls
    again = KnowledgeStore(hashing_embedder, path)
    assert len(again) == base + 2
    assert hashing_embedder.calls == calls  # nothing re-embedded
    assert again.get("my/iron").entry.grasp_type == "Distal Type"
    # the same id again replaces, it does not duplicate
    again.add([("my/iron", _example("hot glue gun", "19"))])
    assert len(again) == base + 2


def test_one_bad_record_rejects_the_call_and_stores_nothing(tmp_path: Path,
                                                            hashing_embedder) -> None:
    store = KnowledgeStore(hashing_embedder, tmp_path / "k.sqlite3")
    base = len(store)
    with pytest.raises(InvalidArgumentError) as err:
        store.add([("", _example()), ("", _example(grasp_type="Flying Grab"))])
    assert err.value.violations[0].field == "records[1].grasp_example.grasp_type"
    assert len(store) == base
    store.close()
    assert len(KnowledgeStore(hashing_embedder, tmp_path / "k.sqlite3")) == base


@pytest.mark.parametrize(("record_id", "entry", "field"), [
    ("type/3", _example(), "records[0].id"),
    ("", GraspExampleEntry(" ", "solder", "handle", "Ring"), "records[0].grasp_example.object"),
    ("", GraspTypeEntry("Ring", 40, "hook"), "records[0].grasp_type.feix_id"),
    ("", GraspTypeEntry("Medium Wrap", 31, "hook"), "records[0].grasp_type.name"),
    ("x" * 129, _example(), "records[0].id"),
])
def test_invalid_records_name_their_field(hashing_embedder, record_id, entry, field) -> None:
    store = KnowledgeStore(hashing_embedder, None)
    with pytest.raises(InvalidArgumentError) as err:
        store.add([(record_id, entry)])
    assert err.value.violations[0].field == field


def test_the_store_refuses_records_beyond_its_capacity(hashing_embedder) -> None:
    store = KnowledgeStore(hashing_embedder, None, max_records=len(builtin_records()) + 1)
    store.add([("", _example())])
    with pytest.raises(InvalidArgumentError, match="at most"):
        store.add([("", _example("glue gun"))])
