"""The openai backend against a real OpenAI-compatible HTTP server on loopback (stdlib, a thread):
what it sends, which answers it uses, which it refuses, and the servicer's fallback."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import pytest

from adavlg.v1 import reasoner_pb2 as pb
from services.reasoner.core import STEP_NAMES, HandTypes, Inference, Step, infer_retrieval
from services.reasoner.llm import OpenAIChatBackend
from services.reasoner.server import CONTEXT_RECORDS, ReasonerServicer
from services.reasoner.store import (
    GraspExampleEntry,
    GraspTypeEntry,
    KnowledgeRecord,
    KnowledgeStore,
)
from services.runtime.config import ConfigError
from services.runtime.errors import FailedPreconditionError
from services.taxonomy import FEIX

CHAT_PATH = "/v1/chat/completions"
MUG = "grasp the mug to pour water"


@dataclass
class FakeChat:
    """What the fake endpoint answers (set by a test) and what it received."""

    url: str = ""  # http://127.0.0.1:PORT/v1
    status: int = 200
    content: str | None = "{}"  # the assistant message's content
    raw: bytes | None = None  # the whole response body instead of a chat completion
    delay_s: float = 0.0
    bodies: list[dict[str, Any]] = field(default_factory=list)
    headers: list[dict[str, str]] = field(default_factory=list)
    paths: list[str] = field(default_factory=list)
    released: threading.Event = field(default_factory=threading.Event)

    def answer(self, **fields: Any) -> None:
        self.content = json.dumps(fields)


def _answer(**overrides: Any) -> dict[str, Any]:
    base = {"task_intent": "pour", "target_object": "mug", "functional_part": "handle",
            "grasp_requirements": "hook the index finger through the handle",
            "grasp_types": ["Ring"]}
    return {**base, **overrides}


@pytest.fixture
def fake_chat() -> Iterator[FakeChat]:
    state = FakeChat()

    class Handler(BaseHTTPRequestHandler):
        def log_message(self, format: str, *args: Any) -> None:  # quiet
            pass

        def do_POST(self) -> None:
            length = int(self.headers.get("content-length", "0"))
            body = self.rfile.read(length)
            state.paths.append(self.path)
            state.headers.append({k.lower(): v for k, v in self.headers.items()})
            state.bodies.append(json.loads(body))
            if state.delay_s:
                state.released.wait(state.delay_s)
            if self.path != CHAT_PATH:
                out, status = b'{"error": "not found"}', 404
            elif state.raw is not None:
                out, status = state.raw, state.status
            else:
                out = json.dumps({"id": "chatcmpl-test", "object": "chat.completion",
                                  "choices": [{"index": 0, "finish_reason": "stop", "message": {
                                      "role": "assistant", "content": state.content}}]}).encode()
                status = state.status
            try:
                self.send_response(status)
                self.send_header("content-type", "application/json")
                self.send_header("content-length", str(len(out)))
                self.end_headers()
                self.wfile.write(out)
            except OSError:  # the client gave up (the timeout test)
                pass

    server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    server.daemon_threads = True
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.02},
                              daemon=True)
    thread.start()
    state.url = f"http://127.0.0.1:{server.server_address[1]}/v1"
    try:
        yield state
    finally:
        state.released.set()  # a sleeping handler returns now
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)


# -- the backend on its own ------------------------------------------------------------------
CONTEXT = (
    KnowledgeRecord("example/002", GraspExampleEntry("mug", "pour", "handle", "Ring",
                                                     "index through the loop"), True),
    KnowledgeRecord("user/abc123", GraspExampleEntry("teapot", "pour", "handle", "Ring"), False),
    KnowledgeRecord("type/31", GraspTypeEntry("Ring", 31, "hook a loop", ("index", "thumb"),
                                              "pad opposition", ("cup handle",)), True),
)
CONTEXT_IDS = tuple(r.id for r in CONTEXT)


def _reference(types: tuple[str, ...] = ("Ring", "Large_Diameter")) -> Inference:
    """A retrieval answer with a distinct confidence per step."""
    conf = dict(zip(STEP_NAMES, (0.91, 0.92, 0.83, 0.74, 0.66), strict=True))
    answers = {"task_intent": "pour", "target_object": "mug", "functional_part": "handle",
               "grasp_requirements": "power grasp", "grasp_types": ", ".join(types)}
    steps = tuple(Step(n, answers[n], ("example/002",), conf[n]) for n in STEP_NAMES)
    return Inference("mug", "handle", types, ((31, 0.9), (1, 0.1)), steps, 0.66, "pour")


def _backend(chat: FakeChat, **kw: Any) -> OpenAIChatBackend:
    return OpenAIChatBackend(chat.url, "test-model", **kw)


def test_a_valid_answer_is_used_and_agreeing_steps_keep_the_references_confidence(
        fake_chat: FakeChat, allegro_types: HandTypes) -> None:
    fake_chat.answer(**_answer(target_object=" Mug ", functional_part="Rim",
                               grasp_types=["Ring", "Tripod", "Ring"]))
    got, why = _backend(fake_chat).infer(MUG, allegro_types, ["mug"], CONTEXT, _reference())
    assert why == "" and got is not None
    assert (got.target_object, got.functional_part, got.task) == ("mug", "rim", "pour")
    assert got.grasp_types == ("Ring", "Tripod")  # duplicates dropped, order kept
    assert got.feix_ranking == ((31, 1.0), (14, 0.5))
    assert [s.name for s in got.steps] == list(STEP_NAMES)
    by_name = {s.name: s for s in got.steps}
    assert by_name["task_intent"].confidence == 0.91  # same as the reference
    assert by_name["target_object"].confidence == 0.92  # same after strip + lower
    assert by_name["functional_part"].confidence == 0.5  # differs
    assert by_name["grasp_requirements"].confidence == 0.5  # never compared
    assert by_name["grasp_types"].confidence == 0.66  # same best type
    assert by_name["grasp_types"].answer == "Ring, Tripod"
    assert all(s.evidence_ids == CONTEXT_IDS for s in got.steps)
    assert got.confidence == 0.5  # the least sure of object, part and types


def test_an_answer_agreeing_everywhere_has_the_references_confidences(
        fake_chat: FakeChat, allegro_types: HandTypes) -> None:
    fake_chat.answer(**_answer(grasp_types=["Large_Diameter"]))
    ref = _reference(("Large_Diameter", "Ring"))
    got, _ = _backend(fake_chat).infer(MUG, allegro_types, [], CONTEXT, ref)
    assert got is not None
    assert [s.confidence for s in got.steps] == [0.91, 0.92, 0.83, 0.5, 0.66]
    assert got.confidence == 0.66
    assert got.feix_ranking == ((1, 1.0),)
    # A different best type than the reference's is 0.5 even when the reference lists it.
    fake_chat.answer(**_answer(grasp_types=["Ring"]))
    got, _ = _backend(fake_chat).infer(MUG, allegro_types, [], CONTEXT, ref)
    assert got is not None and got.steps[4].confidence == 0.5


def test_the_request_carries_the_records_the_hands_types_and_temperature_zero(
        fake_chat: FakeChat, allegro_types: HandTypes) -> None:
    fake_chat.answer(**_answer())
    backend = OpenAIChatBackend(fake_chat.url + "/", "my-model", timeout_s=5)  # trailing slash
    got, _ = backend.infer(MUG, allegro_types, ["mug", "kettle"], CONTEXT, _reference())
    assert got is not None
    assert fake_chat.paths == [CHAT_PATH]
    body = fake_chat.bodies[0]
    assert body["model"] == "my-model"
    assert body["temperature"] == 0
    system, user = body["messages"]
    assert system["role"] == "system" and user["role"] == "user"
    assert MUG in user["content"] and "mug, kettle" in user["content"]
    for record_id in CONTEXT_IDS:
        assert f'"id": "{record_id}"' in user["content"]
    assert "Large_Diameter (Feix Large Diameter)" in user["content"]
    fmt = body["response_format"]
    assert fmt["type"] == "json_schema" and fmt["json_schema"]["strict"] is True
    schema = fmt["json_schema"]["schema"]
    assert set(schema["required"]) == set(STEP_NAMES)
    assert schema["properties"]["grasp_types"]["items"] == {
        "type": "string", "enum": list(allegro_types.names)}
    assert "authorization" not in fake_chat.headers[0]


def test_an_api_key_is_sent_as_a_bearer_token(fake_chat: FakeChat,
                                              dh3_types: HandTypes) -> None:
    fake_chat.answer(**_answer(grasp_types=["pose1"]))
    got, _ = _backend(fake_chat, api_key="sk-test-123").infer(MUG, dh3_types, [], CONTEXT,
                                                             _reference(("pose1",)))
    assert got is not None and got.grasp_types == ("pose1",)
    assert fake_chat.headers[0]["authorization"] == "Bearer sk-test-123"


def test_the_strict_schema_forbids_additional_properties(fake_chat: FakeChat,
                                                         allegro_types: HandTypes) -> None:
    body = _backend(fake_chat).request_body(MUG, allegro_types, [], CONTEXT)
    assert body["response_format"]["json_schema"]["schema"].get("additionalProperties") is False


def _missing_grasp_types() -> str:
    answer = _answer()
    del answer["grasp_types"]
    return json.dumps(answer)


@pytest.mark.parametrize(("setup", "reason"), [
    ({"content": "Sure! The mug, by its handle."}, "invalid answer"),
    ({"content": "```json\n" + json.dumps(_answer()) + "\n```"}, "invalid answer"),
    ({"content": _missing_grasp_types()}, "invalid answer"),
    ({"content": json.dumps(_answer(grasp_types=[]))}, "invalid answer"),
    ({"content": json.dumps(_answer(functional_part=""))}, "invalid answer"),
    ({"content": None}, "invalid answer"),
    ({"content": json.dumps(_answer(grasp_types=["Ring", "Power Sphere"]))},
     "grasp type 'Power Sphere' is not one of"),
    ({"raw": b'{"choices": []}'}, "invalid answer"),
    ({"raw": b"<html>bad gateway</html>"}, "invalid answer"),
    ({"status": 500, "raw": b'{"error": {"message": "boom"}}'}, "HTTP error"),
    ({"status": 401, "content": json.dumps(_answer())}, "HTTP error"),
], ids=["prose", "fenced", "missing-field", "no-types", "empty-part", "null-content",
        "type-not-the-hands", "no-choices", "not-json-body", "http-500", "http-401"])
def test_an_unusable_answer_is_refused_with_a_reason(
        fake_chat: FakeChat, allegro_types: HandTypes, setup: dict[str, Any],
        reason: str) -> None:
    for key, value in setup.items():
        setattr(fake_chat, key, value)
    got, why = _backend(fake_chat).infer(MUG, allegro_types, [], CONTEXT, _reference())
    assert got is None
    assert reason in why
    assert len(fake_chat.bodies) == 1


def test_a_server_slower_than_the_timeout_is_refused_in_time(
        fake_chat: FakeChat, allegro_types: HandTypes) -> None:
    fake_chat.answer(**_answer())
    fake_chat.delay_s = 10.0
    start = time.monotonic()
    got, why = _backend(fake_chat, timeout_s=0.3).infer(MUG, allegro_types, [], CONTEXT,
                                                        _reference())
    elapsed = time.monotonic() - start
    assert got is None and why == "no answer within 0.3 s"
    assert 0.25 <= elapsed < 2.0


def test_no_server_listening_is_an_http_error(allegro_types: HandTypes) -> None:
    from tests.helpers import free_ports

    backend = OpenAIChatBackend(f"http://127.0.0.1:{free_ports(1)[0]}/v1", "m", timeout_s=2)
    got, why = backend.infer(MUG, allegro_types, [], CONTEXT, _reference())
    assert got is None and why.startswith("HTTP error")


def test_without_a_hand_feix_names_in_either_spelling_are_canonical(
        fake_chat: FakeChat) -> None:
    fake_chat.answer(**_answer(grasp_types=["Medium_Wrap", "Medium Wrap", "power sphere"]))
    ref = _reference(("Medium Wrap",))
    got, why = _backend(fake_chat).infer(MUG, None, [], CONTEXT, ref)
    assert why == "" and got is not None
    assert got.grasp_types == ("Medium Wrap", "Power Sphere")
    assert got.feix_ranking == ((3, 1.0), (11, 0.5))
    assert got.steps[4].answer == "Medium Wrap, Power Sphere"
    assert got.steps[4].confidence == 0.66  # "Medium_Wrap" is the reference's "Medium Wrap"
    schema = fake_chat.bodies[0]["response_format"]["json_schema"]["schema"]
    assert schema["properties"]["grasp_types"]["items"]["enum"] == [
        t.name for t in FEIX.values()]
    fake_chat.answer(**_answer(grasp_types=["Medium Wrap", "Pinchy Grip"]))
    got, why = _backend(fake_chat).infer(MUG, None, [], CONTEXT, ref)
    assert got is None and "'Pinchy Grip'" in why


# -- the servicer's choice of backend ----------------------------------------------------------
_ENV = ("ADAVLG_REASONER_BACKEND", "ADAVLG_REASONER_OPENAI_URL", "ADAVLG_REASONER_OPENAI_MODEL",
        "ADAVLG_REASONER_OPENAI_API_KEY", "ADAVLG_REASONER_OPENAI_TIMEOUT_S")


@pytest.fixture
def clean_env(monkeypatch: pytest.MonkeyPatch) -> pytest.MonkeyPatch:
    for name in _ENV:
        monkeypatch.delenv(name, raising=False)
    return monkeypatch


def _servicer(store: KnowledgeStore) -> ReasonerServicer:
    servicer = ReasonerServicer()
    servicer.store = store
    return servicer


def _mug_request(**kw: Any) -> pb.InferRequest:
    return pb.InferRequest(instruction=MUG, hand="allegro", **kw)


def test_garbage_from_the_endpoint_falls_back_to_retrieval(
        fake_chat: FakeChat, clean_env: pytest.MonkeyPatch,
        minilm_store: KnowledgeStore) -> None:
    clean_env.setenv("ADAVLG_REASONER_OPENAI_URL", fake_chat.url)
    fake_chat.content = "I cannot help with that."
    resp = _servicer(minilm_store)._infer(_mug_request(backend=pb.REASONER_BACKEND_OPENAI))
    assert len(fake_chat.bodies) == 1  # it was asked
    assert resp.backend_used == pb.REASONER_BACKEND_RETRIEVAL
    assert (resp.target_object, resp.functional_part) == ("mug", "handle")
    assert resp.grasp_types[0] == "Ring"
    assert resp.request_id == ""  # outside a gRPC call the request id is empty, not an error
    assert resp.timings.stage_ms["infer"] > 0


def test_a_valid_answer_is_used_by_the_servicer_with_the_retrieved_context(
        fake_chat: FakeChat, clean_env: pytest.MonkeyPatch,
        minilm_store: KnowledgeStore, allegro_types: HandTypes) -> None:
    clean_env.setenv("ADAVLG_REASONER_OPENAI_URL", fake_chat.url)
    clean_env.setenv("ADAVLG_REASONER_OPENAI_MODEL", "served-model")
    fake_chat.answer(**_answer(functional_part="body", grasp_types=["Large_Diameter", "Ring"]))
    resp = _servicer(minilm_store)._infer(_mug_request(backend=pb.REASONER_BACKEND_OPENAI))
    assert resp.backend_used == pb.REASONER_BACKEND_OPENAI
    assert (resp.target_object, resp.functional_part) == ("mug", "body")
    assert list(resp.grasp_types) == ["Large_Diameter", "Ring"]
    assert [s.name for s in resp.steps] == list(STEP_NAMES)
    body = fake_chat.bodies[0]
    assert body["model"] == "served-model"
    # The context: the records most like the instruction, then the retrieval's best types.
    ref = infer_retrieval(MUG, minilm_store, allegro_types)
    expected = [r.id for r, _ in minilm_store.search(MUG, top_k=CONTEXT_RECORDS)]
    expected += [f"type/{f}" for f, _ in ref.feix_ranking[:2] if f"type/{f}" not in expected]
    assert list(resp.steps[0].evidence_ids) == expected
    for record_id in expected:
        assert f'"id": "{record_id}"' in body["messages"][1]["content"]


def test_backend_openai_by_default_and_its_timeout_come_from_the_env(
        fake_chat: FakeChat, clean_env: pytest.MonkeyPatch,
        minilm_store: KnowledgeStore) -> None:
    clean_env.setenv("ADAVLG_REASONER_BACKEND", "OpenAI")
    clean_env.setenv("ADAVLG_REASONER_OPENAI_URL", fake_chat.url)
    clean_env.setenv("ADAVLG_REASONER_OPENAI_API_KEY", "k-env")
    clean_env.setenv("ADAVLG_REASONER_OPENAI_TIMEOUT_S", "0.3")
    servicer = _servicer(minilm_store)
    fake_chat.answer(**_answer())
    assert servicer._infer(_mug_request()).backend_used == pb.REASONER_BACKEND_OPENAI
    assert fake_chat.headers[0]["authorization"] == "Bearer k-env"
    # A request may still ask for retrieval: the endpoint is not called.
    resp = servicer._infer(_mug_request(backend=pb.REASONER_BACKEND_RETRIEVAL))
    assert resp.backend_used == pb.REASONER_BACKEND_RETRIEVAL and len(fake_chat.bodies) == 1
    fake_chat.delay_s = 10.0
    start = time.monotonic()
    resp = servicer._infer(_mug_request())
    assert resp.backend_used == pb.REASONER_BACKEND_RETRIEVAL
    assert time.monotonic() - start < 3.0


def test_openai_requested_without_an_endpoint_is_a_failed_precondition(
        clean_env: pytest.MonkeyPatch, minilm_store: KnowledgeStore) -> None:
    servicer = _servicer(minilm_store)
    assert servicer.llm is None
    with pytest.raises(FailedPreconditionError, match="ADAVLG_REASONER_OPENAI_URL"):
        servicer._infer(_mug_request(backend=pb.REASONER_BACKEND_OPENAI))
    resp = servicer._infer(_mug_request())
    assert resp.backend_used == pb.REASONER_BACKEND_RETRIEVAL


@pytest.mark.parametrize("backend", ["openai", "gpt"])
def test_a_bad_backend_config_fails_at_construction(clean_env: pytest.MonkeyPatch,
                                                    backend: str) -> None:
    clean_env.setenv("ADAVLG_REASONER_BACKEND", backend)
    with pytest.raises(ConfigError, match="ADAVLG_REASONER_"):
        ReasonerServicer()
