"""The retrieval backend's steps on instructions written for these tests (not the benchmark's)."""

from __future__ import annotations

from services.reasoner.core import STEP_NAMES, HandTypes, infer_retrieval, object_tokens
from services.reasoner.store import KnowledgeStore


def test_pouring_from_a_mug_holds_the_handle_with_a_ring(minilm_store: KnowledgeStore,
                                                        allegro_types: HandTypes) -> None:
    r = infer_retrieval("grasp the mug to pour water", minilm_store, allegro_types)
    assert (r.task, r.target_object, r.functional_part) == ("pour", "mug", "handle")
    assert r.grasp_types[0] == "Ring"
    assert [s.name for s in r.steps] == list(STEP_NAMES)
    assert all(s.evidence_ids for s in r.steps if s.name != "target_object")
    assert 0.0 < r.confidence <= 1.0


def test_an_object_name_that_is_also_a_verb_is_not_the_task(minilm_store: KnowledgeStore) -> None:
    r = infer_retrieval("hand me the hammer please", minilm_store)
    assert r.task == "handover"
    assert r.functional_part == "head"  # the handle is offered to the receiver


def test_the_purpose_beats_a_generic_pick_up(minilm_store: KnowledgeStore) -> None:
    r = infer_retrieval("pick up the knife and cut the bread", minilm_store)
    assert r.task == "cut"
    assert r.functional_part == "handle"


def test_modal_can_names_no_can(minilm_store: KnowledgeStore) -> None:
    cands = ["can", "mug", "bottle"]
    for text, target in [("can you hand me the mug", "mug"), ("you can take the bottle", "bottle"),
                         ("Can I have the mug, please?", "mug"),
                         ("could you pick up the can", "can"), ("drink from the can", "can")]:
        assert infer_retrieval(text, minilm_store, object_candidates=cands).target_object == (
            target), text
    assert object_tokens("can you hand me the can")[1:] == ["you", "hand", "me", "the", "can"]
    assert object_tokens("can you hand me the can")[0] != "can"


def test_candidates_first_named_or_the_tool_is_the_target(minilm_store: KnowledgeStore) -> None:
    r = infer_retrieval("pour the water from the bottle into the bowl", minilm_store,
                        object_candidates=["bowl", "bottle", "apple"])
    assert r.target_object == "bottle"
    r = infer_retrieval("stir the soup in the pot using the spoon", minilm_store,
                        object_candidates=["pot", "spoon", "mug"])
    assert r.target_object == "spoon"


def test_an_unnamed_object_is_inferred_from_the_task(minilm_store: KnowledgeStore) -> None:
    r = infer_retrieval("I need to write a shopping list", minilm_store,
                        object_candidates=["apple", "pencil", "bucket"])
    assert r.target_object == "pencil"
    assert r.target_object in r.steps[1].answer


def test_an_explicit_part_wins_unless_it_is_the_tool(minilm_store: KnowledgeStore) -> None:
    assert infer_retrieval("lift the pot by its lid", minilm_store).functional_part == "lid"
    r = infer_retrieval("cut the cake with the knife blade", minilm_store)
    assert r.functional_part == "handle"


def test_grasp_types_are_only_the_hands_own(minilm_store: KnowledgeStore,
                                            dh3_types: HandTypes) -> None:
    r = infer_retrieval("give me the apple", minilm_store, dh3_types)
    assert r.grasp_types and set(r.grasp_types) <= set(dh3_types.names)
    empty = HandTypes("nothing", (), ())
    assert infer_retrieval("give me the apple", minilm_store, empty).grasp_types == ()

