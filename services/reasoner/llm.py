"""The `openai` backend: any OpenAI-compatible chat endpoint (vLLM, Ollama, llama.cpp server, a
cloud model) answers the same five steps, given the retrieved records as context and a JSON
schema for its answer. A timeout, an HTTP error or an answer that fails validation returns None,
and the caller falls back to the retrieval backend (DESIGN §5.5).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass

import httpx
from pydantic import BaseModel, Field, ValidationError

from services.reasoner.core import HandTypes, Inference, Step
from services.reasoner.store import KnowledgeRecord
from services.taxonomy import FEIX, feix_id_of


class LlmAnswer(BaseModel):
    """The JSON the model must return; one field per step of the chain of thought."""

    task_intent: str = Field(min_length=1, max_length=200)
    target_object: str = Field(min_length=1, max_length=200)
    functional_part: str = Field(min_length=1, max_length=100)
    grasp_requirements: str = Field(min_length=1, max_length=1000)
    grasp_types: list[str] = Field(min_length=1, max_length=8)


SYSTEM_PROMPT = (
    "You plan robot grasps. Reason in five steps: (1) task intent, (2) target object, "
    "(3) functional part to hold, (4) grasp requirements, (5) grasp types, best first, chosen "
    "only from the allowed list. Use the knowledge records given; answer with JSON only.")


@dataclass(frozen=True)
class OpenAIChatBackend:
    base_url: str  # e.g. http://127.0.0.1:11434/v1
    model: str
    api_key: str = ""
    timeout_s: float = 10.0

    def _allowed(self, hand: HandTypes | None) -> list[str]:
        return list(hand.names) if hand is not None else [t.name for t in FEIX.values()]

    def request_body(self, instruction: str, hand: HandTypes | None,
                     object_candidates: Sequence[str],
                     context: Sequence[KnowledgeRecord]) -> dict:
        records = [{"id": r.id, "kind": r.kind, **{k: v for k, v in r.entry.__dict__.items()
                                                   if k != "kind"}} for r in context]
        allowed = self._allowed(hand)
        if hand is not None:  # say what each of the hand's types is in the taxonomy
            allowed_text = ", ".join(
                f"{n} (Feix {FEIX[f].name})" if f in FEIX else n
                for n, f in zip(hand.names, hand.feix_ids, strict=True))
        else:
            allowed_text = ", ".join(allowed)
        user = (f"Instruction: {instruction}\n"
                f"Objects in the scene: {', '.join(object_candidates) or 'unknown'}\n"
                f"Allowed grasp types: {allowed_text}\n"
                f"Knowledge records: {json.dumps(records, default=list)}")
        # Strict structured outputs (OpenAI) take only a subset of JSON schema: every field
        # required, no extra properties, no length keywords; pydantic checks lengths on return.
        text = {"type": "string"}
        schema = {"type": "object", "additionalProperties": False,
                  "required": list(LlmAnswer.model_fields),
                  "properties": {**{k: text for k in LlmAnswer.model_fields
                                    if k != "grasp_types"},
                                 "grasp_types": {"type": "array", "items": {
                                     "type": "string", "enum": allowed}}}}
        return {"model": self.model, "temperature": 0,
                "messages": [{"role": "system", "content": SYSTEM_PROMPT},
                             {"role": "user", "content": user}],
                "response_format": {"type": "json_schema", "json_schema": {
                    "name": "grasp_specification", "schema": schema, "strict": True}}}

    def infer(self, instruction: str, hand: HandTypes | None,
              object_candidates: Sequence[str], context: Sequence[KnowledgeRecord],
              reference: Inference) -> tuple[Inference | None, str]:
        """(answer, "") or (None, why it was not usable). ``reference`` is the retrieval
        backend's answer: a step the model answers the same way gets that step's confidence,
        one it answers differently 0.5, since the model states none."""
        body = self.request_body(instruction, hand, object_candidates, context)
        headers = {"Authorization": f"Bearer {self.api_key}"} if self.api_key else {}
        try:
            reply = httpx.post(f"{self.base_url.rstrip('/')}/chat/completions", json=body,
                               headers=headers, timeout=self.timeout_s)
            reply.raise_for_status()
            content = reply.json()["choices"][0]["message"]["content"]
            answer = LlmAnswer.model_validate_json(content)
        except httpx.TimeoutException:
            return None, f"no answer within {self.timeout_s:g} s"
        except httpx.HTTPError as exc:
            return None, f"HTTP error: {exc}"
        except (KeyError, IndexError, TypeError, ValueError, ValidationError) as exc:
            return None, f"invalid answer: {str(exc)[:200]}"
        allowed = self._allowed(hand)
        types: list[str] = []
        for name in answer.grasp_types:
            canonical = name if name in allowed else (
                FEIX[feix_id_of(name)].name if hand is None and feix_id_of(name) else "")
            if not canonical:
                return None, f"invalid answer: grasp type '{name}' is not one of {allowed}"
            if canonical not in types:
                types.append(canonical)
        ids = tuple(r.id for r in context)
        ref = {s.name: s for s in reference.steps}

        def step(name: str, answer_text: str, same: bool) -> Step:
            return Step(name, answer_text, ids, ref[name].confidence if same else 0.5)

        obj = answer.target_object.strip().lower()
        part = answer.functional_part.strip().lower()
        task = answer.task_intent.strip().lower()
        steps = (step("task_intent", task, task == reference.task),
                 step("target_object", obj, obj == reference.target_object),
                 step("functional_part", part, part == reference.functional_part),
                 step("grasp_requirements", answer.grasp_requirements, False),
                 step("grasp_types", ", ".join(types),
                      bool(reference.grasp_types) and types[0] == reference.grasp_types[0]))
        hand_feix = dict(zip(hand.names, hand.feix_ids, strict=True)) if hand else {}
        ranking = tuple((hand_feix.get(t, feix_id_of(t) or 0), 1.0 / (k + 1))
                        for k, t in enumerate(types))
        confidence = min(s.confidence for s in (steps[1], steps[2], steps[4]))
        return Inference(obj, part, tuple(types), ranking, steps, confidence, task), ""
