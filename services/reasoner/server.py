"""ReasonerService servicer: decode -> store / core -> encode.

Config: ADAVLG_REASONER_STORE (SQLite file for added records and cached embeddings; empty =
memory only), ADAVLG_REASONER_BACKEND (retrieval | openai: the backend a request that names
none gets), ADAVLG_REASONER_OPENAI_URL / _MODEL / _API_KEY / _TIMEOUT_S for the openai backend.
"""

from __future__ import annotations

import asyncio
import os
import time

import grpc

from adavlg.codecs import InvalidArgumentError
from adavlg.v1 import reasoner_pb2 as pb
from adavlg.v1 import reasoner_pb2_grpc as pb_grpc
from services.hands.registry import list_hands, load_hand
from services.reasoner.core import HandTypes, Inference, infer_retrieval
from services.reasoner.llm import OpenAIChatBackend
from services.reasoner.store import (
    GraspExampleEntry,
    GraspTypeEntry,
    KnowledgeRecord,
    KnowledgeStore,
    clean_text,
)
from services.runtime.config import ConfigError, env_float, env_str
from services.runtime.errors import FailedPreconditionError, NotFoundError
from services.runtime.interceptors import current_request_id
from services.runtime.logs import get_logger
from services.runtime.server import ServiceDefinition

DEFAULT_STORE_PATH = ".adavlg/reasoner/knowledge.sqlite3"
MAX_INSTRUCTION_CHARS = 2_000
MAX_CANDIDATES = 64
MAX_TOP_K = 100
DEFAULT_TOP_K = 5
MAX_ADD = 1_000
CONTEXT_RECORDS = 8  # records the openai backend is given

_KIND = {pb.KNOWLEDGE_KIND_UNSPECIFIED: None, pb.KNOWLEDGE_KIND_GRASP_TYPE: "grasp_type",
         pb.KNOWLEDGE_KIND_GRASP_EXAMPLE: "grasp_example"}
_log = get_logger("adavlg.reasoner")


def hand_types(name: str) -> HandTypes:
    if name not in list_hands():
        raise NotFoundError(f"unknown hand '{name}'; known: {', '.join(list_hands())}")
    try:
        spec = load_hand(name, with_tables=False).spec
    except Exception as exc:  # a user hand's files can fail in any way
        raise FailedPreconditionError(f"hand '{name}' is broken: {exc}") from exc
    return HandTypes(name, tuple(t.name for t in spec.grasp_types),
                     tuple(t.feix_id for t in spec.grasp_types))


def hands_by_feix() -> dict[int, list[str]]:
    """Feix number -> the hands that implement it, read from the registry (hands are data)."""
    out: dict[int, list[str]] = {}
    for name in list_hands():
        try:
            ids = {t.feix_id for t in load_hand(name, with_tables=False).spec.grasp_types}
        except Exception:  # a broken user hand implements nothing it can serve
            continue
        for f in ids:
            out.setdefault(f, []).append(name)
    return out


def record_to_pb(record: KnowledgeRecord, hands: dict[int, list[str]]) -> pb.KnowledgeRecord:
    e = record.entry
    if isinstance(e, GraspTypeEntry):
        return pb.KnowledgeRecord(id=record.id, grasp_type=pb.GraspTypeRecord(
            name=e.name, feix_id=e.feix_id, functional_intent=e.functional_intent,
            active_fingers=e.active_fingers, contact_constraints=e.contact_constraints,
            use_cases=e.use_cases, hands=hands.get(e.feix_id, []) if e.feix_id else []))
    return pb.KnowledgeRecord(id=record.id, grasp_example=pb.GraspExampleRecord(
        object=e.object, task=e.task, functional_part=e.functional_part,
        grasp_type=e.grasp_type, reason=e.reason))


def record_from_pb(msg: pb.KnowledgeRecord, where: str) -> tuple[str, GraspTypeEntry |
                                                                  GraspExampleEntry]:
    which = msg.WhichOneof("record")
    if which == "grasp_type":
        t = msg.grasp_type
        return msg.id, GraspTypeEntry(t.name, t.feix_id, t.functional_intent,
                                      tuple(t.active_fingers), t.contact_constraints,
                                      tuple(t.use_cases))
    if which == "grasp_example":
        x = msg.grasp_example
        return msg.id, GraspExampleEntry(x.object, x.task, x.functional_part, x.grasp_type,
                                         x.reason)
    raise InvalidArgumentError.single(f"{where}.record",
                                      "set grasp_type or grasp_example")


def inference_to_pb(result: Inference, backend: int, elapsed_ms: float) -> pb.InferResponse:
    response = pb.InferResponse(
        request_id=current_request_id(), target_object=result.target_object,
        functional_part=result.functional_part, grasp_types=result.grasp_types,
        confidence=result.confidence, backend_used=backend)
    for s in result.steps:
        response.steps.add(name=s.name, answer=s.answer, evidence_ids=s.evidence_ids,
                           confidence=s.confidence)
    response.timings.stage_ms["infer"] = elapsed_ms
    return response


class ReasonerServicer(pb_grpc.ReasonerServiceServicer):
    def __init__(self) -> None:
        self.store: KnowledgeStore | None = None
        backend = env_str("ADAVLG_REASONER_BACKEND", "retrieval").lower()
        if backend not in ("retrieval", "openai"):
            raise ConfigError(f"ADAVLG_REASONER_BACKEND={backend}: one of retrieval, openai")
        url = env_str("ADAVLG_REASONER_OPENAI_URL", "")
        self.llm = OpenAIChatBackend(
            url, env_str("ADAVLG_REASONER_OPENAI_MODEL", "default"),
            os.environ.get("ADAVLG_REASONER_OPENAI_API_KEY", ""),
            env_float("ADAVLG_REASONER_OPENAI_TIMEOUT_S", 10.0)) if url else None
        if backend == "openai" and self.llm is None:
            raise ConfigError("ADAVLG_REASONER_BACKEND=openai needs ADAVLG_REASONER_OPENAI_URL")
        self.default_backend = (pb.REASONER_BACKEND_OPENAI if backend == "openai"
                                else pb.REASONER_BACKEND_RETRIEVAL)

    async def load(self) -> None:
        from services.embedding import default_embedder

        path = env_str("ADAVLG_REASONER_STORE", DEFAULT_STORE_PATH)
        embedder = await asyncio.to_thread(default_embedder)
        self.store = await asyncio.to_thread(KnowledgeStore, embedder, path or None)
        _log.info("knowledge store ready", records=len(self.store), path=path or ":memory:",
                  embedder=embedder.name)

    async def close(self) -> None:
        if self.store is not None:
            self.store.close()

    def _store(self) -> KnowledgeStore:
        if self.store is None:
            raise FailedPreconditionError("the knowledge store is still loading")
        return self.store

    # -- Infer ---------------------------------------------------------------------------------
    def _infer(self, request: pb.InferRequest) -> pb.InferResponse:
        start = time.perf_counter()
        instruction = clean_text(request.instruction, "instruction",
                                 max_chars=MAX_INSTRUCTION_CHARS)
        if len(request.object_candidates) > MAX_CANDIDATES:
            raise InvalidArgumentError.single("object_candidates",
                                              f"more than {MAX_CANDIDATES} objects")
        candidates = [clean_text(c, f"object_candidates[{i}]", max_chars=200)
                      for i, c in enumerate(request.object_candidates)]
        if request.backend not in pb.ReasonerBackend.values():
            raise InvalidArgumentError.single(
                "backend", f"undefined value {request.backend}; one of "
                f"{', '.join(pb.ReasonerBackend.keys())}")
        backend = request.backend or self.default_backend
        if backend == pb.REASONER_BACKEND_OPENAI and self.llm is None:
            raise FailedPreconditionError(
                "backend REASONER_BACKEND_OPENAI: this reasoner has no endpoint "
                "(set ADAVLG_REASONER_OPENAI_URL to an OpenAI-compatible /v1 URL)")
        hand = hand_types(request.hand) if request.hand else None
        store = self._store()
        result = infer_retrieval(instruction, store, hand, candidates)
        used = pb.REASONER_BACKEND_RETRIEVAL
        if backend == pb.REASONER_BACKEND_OPENAI and self.llm is not None:
            context = [r for r, _ in store.search(instruction, top_k=CONTEXT_RECORDS)]
            context += [r for f, _ in result.feix_ranking[:2]
                        if (r := store.get(f"type/{f}")) is not None and r not in context]
            answer, why = self.llm.infer(instruction, hand, candidates, context, result)
            if answer is not None:
                result, used = answer, pb.REASONER_BACKEND_OPENAI
            else:
                _log.warning("openai backend unusable, answered by retrieval", reason=why)
        return inference_to_pb(result, used, (time.perf_counter() - start) * 1e3)

    async def Infer(self, request: pb.InferRequest,
                    context: grpc.aio.ServicerContext) -> pb.InferResponse:
        return await asyncio.to_thread(self._infer, request)

    # -- knowledge -------------------------------------------------------------------------------
    def _search(self, request: pb.SearchKnowledgeRequest) -> pb.SearchKnowledgeResponse:
        start = time.perf_counter()
        query = clean_text(request.query, "query", max_chars=MAX_INSTRUCTION_CHARS)
        if request.kind not in _KIND:
            raise InvalidArgumentError.single("kind", f"undefined value {request.kind}")
        if request.top_k > MAX_TOP_K:
            raise InvalidArgumentError.single("top_k", f"at most {MAX_TOP_K}")
        hits = self._store().search(query, _KIND[request.kind], request.top_k or DEFAULT_TOP_K)
        hands = hands_by_feix()
        response = pb.SearchKnowledgeResponse(request_id=current_request_id())
        for record, similarity in hits:
            response.hits.add(record=record_to_pb(record, hands), similarity=similarity)
        response.timings.stage_ms["search"] = (time.perf_counter() - start) * 1e3
        return response

    async def SearchKnowledge(self, request: pb.SearchKnowledgeRequest,
                              context: grpc.aio.ServicerContext) -> pb.SearchKnowledgeResponse:
        return await asyncio.to_thread(self._search, request)

    def _add(self, request: pb.AddKnowledgeRequest) -> pb.AddKnowledgeResponse:
        if not request.records:
            raise InvalidArgumentError.single("records", "must hold at least one record")
        if len(request.records) > MAX_ADD:
            raise InvalidArgumentError.single("records", f"more than {MAX_ADD} in one call")
        items = [record_from_pb(r, f"records[{i}]") for i, r in enumerate(request.records)]
        store = self._store()
        ids = store.add(items)
        return pb.AddKnowledgeResponse(request_id=current_request_id(), ids=ids,
                                       total_records=len(store))

    async def AddKnowledge(self, request: pb.AddKnowledgeRequest,
                           context: grpc.aio.ServicerContext) -> pb.AddKnowledgeResponse:
        return await asyncio.to_thread(self._add, request)


def definition() -> ServiceDefinition:
    servicer = ReasonerServicer()
    return ServiceDefinition("reasoner", servicer, pb_grpc.add_ReasonerServiceServicer_to_server,
                             load=servicer.load, close=servicer.close)
