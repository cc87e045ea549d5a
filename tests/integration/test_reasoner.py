"""The reasoner as a real process: Infer over gRPC, and its knowledge store over the gateway's
/v1/knowledge and gRPC. The stack is shared: every expectation is relative to what the store
held when the test read it, and every record a test adds has a name of its own."""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from typing import Any

import grpc
import httpx
import pytest

from adavlg.rich_status import field_violations
from adavlg.v1 import reasoner_pb2 as pb
from adavlg.v1 import reasoner_pb2_grpc as pb_grpc
from services.reasoner.core import STEP_NAMES
from services.reasoner.store import GraspExampleEntry
from tests.conftest import Stack

PROBLEM_JSON = "application/problem+json"


@pytest.fixture(scope="module")
def reasoner(stack: Stack) -> Iterator[pb_grpc.ReasonerServiceStub]:
    with grpc.insecure_channel(stack.grpc_target("reasoner")) as channel:
        yield pb_grpc.ReasonerServiceStub(channel)


def _tag() -> str:
    """Letters only (the reasoner's words are [a-z]+), unique per call."""
    return "".join(chr(ord("a") + int(c, 16)) for c in uuid.uuid4().hex[:8])


def _example(obj: str, task: str, part: str, grasp_type: str, reason: str = "",
             record_id: str = "") -> dict[str, Any]:
    return {"id": record_id, "grasp_example": {"object": obj, "task": task,
                                               "functional_part": part,
                                               "grasp_type": grasp_type, "reason": reason}}


def _post(stack: Stack, *records: dict[str, Any]) -> httpx.Response:
    return httpx.post(f"{stack.http_url}/v1/knowledge", json={"records": list(records)},
                      timeout=30)


def _search(stack: Stack, query: str, kind: str = "grasp_example",
            top_k: int = 5) -> list[dict[str, Any]]:
    resp = httpx.get(f"{stack.http_url}/v1/knowledge", timeout=30,
                     params={"query": query, "kind": kind, "top_k": top_k})
    assert resp.status_code == 200, resp.text
    return resp.json()["hits"]


def _problem_fields(resp: httpx.Response) -> list[str]:
    assert resp.status_code == 422, resp.text
    assert resp.headers["content-type"] == PROBLEM_JSON
    body = resp.json()
    assert body["status"] == 422 and body["request_id"] == resp.headers["x-request-id"]
    return [e["field"] for e in body["errors"]]


def _total(stack: Stack, probe_id: str) -> int:
    """Records in the store now: re-adding (replacing) a probe record adds none."""
    resp = _post(stack, _example("probe flask", "hold", "neck", "Medium Wrap",
                                 record_id=probe_id))
    assert resp.status_code == 201, resp.text
    return resp.json()["total_records"]


# -- Infer -------------------------------------------------------------------------------------
def test_infer_pours_from_the_mug_by_its_handle_with_a_ring(
        reasoner: pb_grpc.ReasonerServiceStub) -> None:
    resp, call = reasoner.Infer.with_call(
        pb.InferRequest(instruction="grasp the mug to pour water", hand="allegro"), timeout=30,
        metadata=(("x-request-id", "it-reasoner-mug"),))
    assert (resp.target_object, resp.functional_part) == ("mug", "handle")
    assert resp.grasp_types[0] == "Ring"
    assert [s.name for s in resp.steps] == list(STEP_NAMES)
    assert resp.request_id == "it-reasoner-mug"
    assert ("x-request-id", "it-reasoner-mug") in tuple(call.trailing_metadata())
    assert resp.timings.stage_ms["infer"] > 0
    assert resp.backend_used == pb.REASONER_BACKEND_RETRIEVAL
    assert 0 < resp.confidence <= 1
    # Without a hand the types are Feix names; the allegro's are its own.
    free = reasoner.Infer(pb.InferRequest(instruction="grasp the mug to pour water"), timeout=30)
    assert free.grasp_types[0] == "Ring" and free.request_id  # an id is made up when none sent


def test_infer_rejects_an_unknown_hand_and_an_empty_instruction(
        reasoner: pb_grpc.ReasonerServiceStub) -> None:
    with pytest.raises(grpc.RpcError) as err:
        reasoner.Infer(pb.InferRequest(instruction="pick up the cup", hand="no-such-hand"),
                       timeout=30)
    assert err.value.code() == grpc.StatusCode.NOT_FOUND
    assert "no-such-hand" in err.value.details()
    for blank in ("", "   \n\t"):
        with pytest.raises(grpc.RpcError) as err:
            reasoner.Infer(pb.InferRequest(instruction=blank, hand="allegro"), timeout=30)
        assert err.value.code() == grpc.StatusCode.INVALID_ARGUMENT
        assert [v.field for v in field_violations(err.value)] == ["instruction"]


# -- knowledge ---------------------------------------------------------------------------------
def test_an_added_example_is_found_over_http_and_grpc_and_replaced_by_its_id(
        stack: Stack, reasoner: pb_grpc.ReasonerServiceStub) -> None:
    tag = _tag()
    record_id = f"it/example-{tag}"
    obj = f"crystal {tag} decanter"
    entry = GraspExampleEntry(obj, "swirl", "stem", "Tip Pinch", "thin glass stem")
    posted = _post(stack, _example(obj, "Swirl", " stem ", "tip_pinch", "thin glass stem",
                                   record_id=record_id))
    assert posted.status_code == 201, posted.text
    added = posted.json()
    assert added["ids"] == [record_id] and added["request_id"] == posted.headers["x-request-id"]
    total = added["total_records"]

    hits = _search(stack, entry.text())
    assert hits[0]["record"] == {"id": record_id, "grasp_type": None, "grasp_example": {
        "object": obj, "task": "swirl", "functional_part": "stem",  # stored normalised
        "grasp_type": "Tip Pinch", "reason": "thin glass stem"}}
    assert hits[0]["similarity"] == pytest.approx(1.0, abs=1e-3)
    assert all(h["record"]["grasp_example"] is not None for h in hits)

    found = reasoner.SearchKnowledge(pb.SearchKnowledgeRequest(
        query=entry.text(), kind=pb.KNOWLEDGE_KIND_GRASP_EXAMPLE, top_k=3), timeout=30)
    assert found.hits[0].record.id == record_id
    assert found.hits[0].record.grasp_example.functional_part == "stem"
    assert found.request_id and found.timings.stage_ms["search"] >= 0

    # The same id again replaces the record: nothing added, the new content served.
    again = _post(stack, _example(obj, "swirl", "base", "Power Disk", record_id=record_id))
    assert again.status_code == 201, again.text
    assert again.json()["ids"] == [record_id] and again.json()["total_records"] == total
    replaced = GraspExampleEntry(obj, "swirl", "base", "Power Disk")
    hits = _search(stack, replaced.text(), top_k=20)
    assert hits[0]["record"]["id"] == record_id
    assert hits[0]["record"]["grasp_example"]["functional_part"] == "base"
    assert [h["record"]["id"] for h in _search(stack, entry.text(), top_k=20)].count(
        record_id) == 1

    # An empty id is a new record with an id the store makes up.
    fresh = _post(stack, _example(f"{obj} lid", "open", "knob", "Tripod"))
    assert fresh.status_code == 201
    assert fresh.json()["ids"][0].startswith("user/")
    assert fresh.json()["total_records"] == total + 1


def test_bad_records_are_422_naming_the_field_and_store_nothing(stack: Stack) -> None:
    probe = f"it/probe-{_tag()}"
    before = _total(stack, probe)
    obj = f"gizmo {_tag()}"

    assert _problem_fields(_post(stack, _example(obj, "spin", "rim", "Mega Grip"))) == [
        "records[0].grasp_example.grasp_type"]
    # All or nothing: a good record before a bad one is not stored either.
    good = _example(obj, "spin", "rim", "Tripod", record_id=f"it/good-{_tag()}")
    bad = _example(obj, "spin", "rim", "99")
    assert _problem_fields(_post(stack, good, bad)) == ["records[1].grasp_example.grasp_type"]
    builtin = _example(obj, "spin", "rim", "Tripod", record_id="type/3")
    assert _problem_fields(_post(stack, builtin)) == ["records[0].id"]
    assert _problem_fields(_post(stack, {"id": "x"})) == ["records[0]"]
    both = {**_example(obj, "spin", "rim", "Tripod"),
            "grasp_type": {"name": "Tripod", "feix_id": 14, "functional_intent": "tips"}}
    assert _problem_fields(_post(stack, both)) == ["records[0]"]
    assert _problem_fields(_post(stack, _example("", "spin", "rim", "Tripod"))) == [
        "records[0].grasp_example.object"]
    assert _problem_fields(_post(stack)) == ["records"]
    assert _problem_fields(httpx.post(f"{stack.http_url}/v1/knowledge", json={}, timeout=30)) \
        == ["records"]

    assert _total(stack, probe) == before
    hits = _search(stack, GraspExampleEntry(obj, "spin", "rim", "Tripod").text(), top_k=20)
    assert obj not in [h["record"]["grasp_example"]["object"] for h in hits]


def test_bad_searches_are_422(stack: Stack, reasoner: pb_grpc.ReasonerServiceStub) -> None:
    for params in ({"query": ""}, {"query": "mug", "kind": "spoon"},
                   {"query": "mug", "top_k": 0}, {"query": "mug", "top_k": 101}):
        resp = httpx.get(f"{stack.http_url}/v1/knowledge", params=params, timeout=30)
        assert resp.status_code == 422 and resp.headers["content-type"] == PROBLEM_JSON
    with pytest.raises(grpc.RpcError) as err:
        reasoner.SearchKnowledge(pb.SearchKnowledgeRequest(query="mug", top_k=101), timeout=30)
    assert err.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert [v.field for v in field_violations(err.value)] == ["top_k"]


def test_a_record_added_over_http_changes_what_infer_answers(
        stack: Stack, reasoner: pb_grpc.ReasonerServiceStub) -> None:
    obj = f"zorblat{_tag()}"
    instruction = f"polish the {obj}"
    before = reasoner.Infer(pb.InferRequest(instruction=instruction, hand=""), timeout=30)
    assert before.target_object == obj  # named, but nothing is known about it
    assert (before.functional_part, before.grasp_types[0]) != ("knob", "Tripod")

    posted = _post(stack, _example(obj, "polish", "knob", "Tripod", "a small knob on top"))
    assert posted.status_code == 201, posted.text
    after = reasoner.Infer(pb.InferRequest(instruction=instruction, hand=""), timeout=30)
    assert (after.target_object, after.functional_part) == (obj, "knob")
    assert after.grasp_types[0] == "Tripod"
    assert posted.json()["ids"][0] in after.steps[2].evidence_ids  # the part came from it
