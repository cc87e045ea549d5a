"""Mode functional in the gateway: perception -> reasoner -> grounding -> base policy, and
mode cluttered on a chosen object (grounding's CGRs of it), with backends that record what
they were asked (the composition, not the models, is under test)."""

from __future__ import annotations

import asyncio
from types import SimpleNamespace

import grpc
import numpy as np
import pytest

from adavlg.codecs import InvalidArgumentError, to_ndarray
from adavlg.v1 import grasp_pb2, mapper_pb2, perception_pb2, reasoner_pb2, scorer_pb2, types_pb2
from services.gateway.orchestrator import GraspPlanner
from services.runtime.errors import ServiceError, to_rpc_status


class _Unimplemented(grpc.aio.AioRpcError):
    def __init__(self) -> None:
        super().__init__(grpc.StatusCode.UNIMPLEMENTED, grpc.aio.Metadata(),
                         grpc.aio.Metadata(), "no model")


def _cloud(n: int, inst: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(inst)
    return rng.normal(size=(n, 3)).astype(np.float32) * 0.02 + [0.1 * inst, 0, 0.05], \
        np.full(n, inst, np.int32)


class _Perception:
    def __init__(self, alternatives: tuple[str, ...] = (), object_cgrs: int = 0) -> None:
        self.ground_requests: list[perception_pb2.GroundRequest] = []
        self.alternatives = list(alternatives)
        self.object_cgrs = object_cgrs  # how many CGRs of its own grounding sends

    async def Perceive(self, request, **_):
        (p1, i1), (p2, i2) = _cloud(50, 1), _cloud(50, 2)
        points, ids = np.concatenate([p1, p2]), np.concatenate([i1, i2])
        return perception_pb2.PerceiveResponse(
            scene_id="s1", points_m=to_ndarray(points), normals=to_ndarray(points * 0 + [0, 0, 1]),
            instance_ids=to_ndarray(ids), table_z_m=0.0,
            instances=[perception_pb2.SceneInstance(instance_id=1, point_count=50, label="mug",
                                                    alternative_labels=self.alternatives),
                       perception_pb2.SceneInstance(instance_id=2, point_count=50, label="")])

    async def Ground(self, request, **_):
        self.ground_requests.append(request)
        resp = perception_pb2.GroundResponse(instance_id=1, confidence=0.8, part="handle")
        points, _ = _cloud(50, 1)
        resp.interface.object.points_m.CopyFrom(to_ndarray(points))
        resp.interface.object.instance_id = 1
        c = resp.interface.cgrs
        c.contact_points_m.CopyFrom(to_ndarray(points[:3]))
        if self.object_cgrs:
            own = resp.object_cgrs
            own.contact_points_m.CopyFrom(to_ndarray(points[:self.object_cgrs]))
            own.widths_m.CopyFrom(to_ndarray(np.full(self.object_cgrs, 0.02, np.float32)))
        return resp


class _Reasoner:
    def __init__(self) -> None:
        self.requests: list[reasoner_pb2.InferRequest] = []

    async def Infer(self, request, **_):
        self.requests.append(request)
        return reasoner_pb2.InferResponse(
            target_object="mug", functional_part="handle", grasp_types=["Ring", "Tripod"],
            confidence=0.9, steps=[reasoner_pb2.ReasoningStep(name=n, answer="x")
                                   for n in ("task_intent", "target_object", "functional_part",
                                             "grasp_requirements", "grasp_types")])


def _refusal(field: str) -> grpc.aio.AioRpcError:
    """The mapper's INVALID_ARGUMENT, field violation and all, as the gateway receives it."""
    status = to_rpc_status(InvalidArgumentError.single(field, "lies 3 cm off the object"))
    return grpc.aio.AioRpcError(status.code, grpc.aio.Metadata(),
                                grpc.aio.Metadata(*status.trailing_metadata), status.details)


class _RefusingMapper:
    """Refuses its first ``refusals`` calls naming ``field``, then maps like ``_Mapper``."""

    def __init__(self, field: str, refusals: int = 1) -> None:
        self.field, self.refusals = field, refusals
        self.inner = _Mapper()

    async def GetHand(self, request, **_):
        return mapper_pb2.GetHandResponse()

    async def Map(self, request, **_):
        if self.refusals:
            self.refusals -= 1
            raise _refusal(self.field)
        return await self.inner.Map(request)


class _Mapper:
    """Grasps from its ``succeed_at``-th call on (1 = always); records every MapRequest."""

    def __init__(self, succeed_at: int = 1) -> None:
        self.succeed_at = succeed_at
        self.requests: list[mapper_pb2.MapRequest] = []

    async def GetHand(self, request, **_):
        return mapper_pb2.GetHandResponse()

    async def Map(self, request, **_):
        self.requests.append(request)
        if len(self.requests) < self.succeed_at:
            return mapper_pb2.MapResponse()
        return mapper_pb2.MapResponse(grasps=[types_pb2.HandGrasp(hand="allegro",
                                                                  grasp_type="Ring", score=0.7)])


class _Scorer:
    """No model, or betas given per call (one grasp per plan here)."""

    def __init__(self, betas: list[float] | None = None) -> None:
        self.betas = betas

    async def Score(self, request, **_):
        if self.betas is None:
            raise _Unimplemented()
        beta = self.betas.pop(0)
        return scorer_pb2.ScoreResponse(stability=to_ndarray(np.array([beta], np.float32)),
                                        contact_counts=to_ndarray(np.array([3], np.int32)),
                                        model_version="fake.pt@0")


def _plan(mapper: _Mapper, scorer: _Scorer | None = None, perception: _Perception | None = None,
          mode: int = grasp_pb2.GRASP_MODE_FUNCTIONAL,
          **fields) -> tuple[grasp_pb2.PlanGraspResponse, SimpleNamespace]:
    backends = SimpleNamespace(perception=perception or _Perception(), reasoner=_Reasoner(),
                               mapper=mapper, scorer=scorer or _Scorer())
    planner = GraspPlanner(backends)  # type: ignore[arg-type]
    request = grasp_pb2.PlanGraspRequest(hand="allegro", mode=mode,
                                         views=[types_pb2.CameraView()], **fields)
    return asyncio.run(planner.plan(request)), backends


def test_the_instruction_decides_object_part_and_types() -> None:
    response, b = _plan(_Mapper(), instruction="grasp the mug to pour water")
    infer = b.reasoner.requests[0]
    assert infer.instruction == "grasp the mug to pour water" and infer.hand == "allegro"
    assert list(infer.object_candidates) == ["mug"]  # perception's labels, unlabeled dropped
    ground = b.perception.ground_requests[0]
    assert (ground.scene_id, ground.object_phrase, ground.part_phrase) == ("s1", "mug", "handle")
    assert list(b.mapper.requests[0].interface.grasp_types) == ["Ring", "Tripod"]
    t = response.target
    assert (t.instance_id, t.object, t.functional_part) == (1, "mug", "handle")
    assert [s.name for s in t.steps][:5] == ["task_intent", "target_object", "functional_part",
                                             "grasp_requirements", "grasp_types"]
    assert t.confidence == pytest.approx(0.8)
    assert {"perception", "reasoner", "grounding", "mapper"} <= set(response.timings.stage_ms)
    assert response.mode == grasp_pb2.GRASP_MODE_FUNCTIONAL and len(response.grasps) == 1


def test_client_types_restrict_the_inferred_ones() -> None:
    _, b = _plan(_Mapper(), instruction="pour with the mug",
                 constraints=types_pb2.GraspConstraints(grasp_types=["Tripod", "Lateral"]))
    assert list(b.mapper.requests[0].interface.grasp_types) == ["Tripod"]


def test_no_grasp_of_the_inferred_types_falls_back_and_says_so() -> None:
    response, b = _plan(_Mapper(succeed_at=2), instruction="grasp the mug to pour water")
    assert [list(r.interface.grasp_types) for r in b.mapper.requests] == [["Ring", "Tripod"], []]
    assert len(response.grasps) == 1
    assert response.target.steps[-1].name == "grounding"
    assert response.target.steps[-1].answer == ("Ring, Tripod on the handle: no executable "
                                                "grasp; planned with every allowed type on "
                                                "the part")
    assert list(response.target.grasp_types) == ["Ring", "Tripod"]  # inferred, though unused
    assert "mapper.attempt_1" in response.timings.stage_ms


def test_nothing_on_the_part_plans_on_the_whole_object() -> None:
    response, b = _plan(_Mapper(succeed_at=3), instruction="grasp the mug to pour water")
    part, whole = b.mapper.requests[0].interface, b.mapper.requests[2].interface
    assert len(part.cgrs.contact_points_m.shape) and part.cgrs.contact_points_m.shape[0] == 3
    assert list(whole.grasp_types) == ["Ring", "Tripod"]
    assert whole.object.instance_id == 1  # the grounded object, all of its scene CGRs
    assert "anywhere on the object" in response.target.steps[-1].answer


def test_the_whole_object_plan_uses_the_instances_own_cgrs() -> None:
    _, b = _plan(_Mapper(succeed_at=3), perception=_Perception(object_cgrs=7),
                 instruction="grasp the mug to pour water")
    whole = b.mapper.requests[2].interface
    assert whole.cgrs.contact_points_m.shape[0] == 7 and whole.object.instance_id == 1


def test_no_grasp_anywhere_says_why() -> None:
    response, b = _plan(_Mapper(succeed_at=99), instruction="grasp the mug to pour water")
    assert len(b.mapper.requests) == 4 and not response.grasps
    assert response.empty_reason.startswith("on the mug (instance 1)")


def test_a_client_target_overrides_the_phrase() -> None:
    _, b = _plan(_Mapper(), instruction="grasp the mug",
                 target=types_pb2.TargetSelector(instance_id=2))
    assert b.perception.ground_requests[0].target.instance_id == 2


@pytest.mark.parametrize(("fields", "field"), [
    ({"instruction": "  "}, "instruction"),
    ({"instruction": "x" * 2001}, "instruction"),
])
def test_a_bad_instruction_is_refused_naming_it(fields, field) -> None:
    with pytest.raises(InvalidArgumentError) as err:
        _plan(_Mapper(), **fields)
    assert err.value.violations[0].field == field


def test_a_part_grasp_predicted_to_drop_gives_way_to_a_stable_one() -> None:
    # attempts: part/inferred 0.2, part/all 0.3, object/inferred 0.9 -> the third is planned
    response, b = _plan(_Mapper(), _Scorer([0.2, 0.3, 0.9]),
                        instruction="grasp the mug to pour water")
    assert len(b.mapper.requests) == 3
    assert response.grasps[0].score == pytest.approx(0.9)
    assert response.target.steps[-1].answer.startswith(
        "Ring, Tripod on the handle: none predicted stable (best beta 0.20)")


def test_when_nothing_is_stable_the_likeliest_to_hold_is_planned_and_said() -> None:
    # attempts: part/inferred 0.2, part/all 0.3, object/inferred 0.1, object/all 0.25
    response, b = _plan(_Mapper(), _Scorer([0.2, 0.3, 0.1, 0.25]),
                        instruction="grasp the mug to pour water")
    assert len(b.mapper.requests) == 4
    assert response.grasps[0].score == pytest.approx(0.3)  # the second attempt's
    assert list(b.mapper.requests[1].interface.grasp_types) == []  # every allowed type
    step = response.target.steps[-1]
    assert step.name == "grounding" and step.answer.startswith("no attempt has a grasp "
                                                               "predicted stable")
    assert step.answer.endswith("planned the likeliest to hold: every allowed type on the part")
    assert "mapper.attempt_1" in response.timings.stage_ms
    assert "mapper.attempt_2" not in response.timings.stage_ms  # it is the plan's own "mapper"


def test_labels_an_instance_may_also_have_are_object_candidates() -> None:
    _, b = _plan(_Mapper(), perception=_Perception(alternatives=("cup", "bowl")),
                 instruction="pick up the cup")
    assert list(b.reasoner.requests[0].object_candidates) == ["bowl", "cup", "mug"]


def test_a_refused_internal_interface_gives_way_to_the_next_attempt() -> None:
    response, _ = _plan(_RefusingMapper("interface.cgrs[3].contact_point_m"),
                        instruction="grasp the mug to pour water")
    assert len(response.grasps) == 1
    assert "refused by the mapper" in response.target.steps[-1].answer


def test_every_attempt_refused_is_an_internal_error_not_the_clients() -> None:
    with pytest.raises(ServiceError) as err:
        _plan(_RefusingMapper("interface.cgrs[3].contact_point_m", refusals=9),
              instruction="grasp the mug to pour water")
    assert err.value.code == grpc.StatusCode.INTERNAL and "refused" in str(err.value)


def test_a_refusal_of_the_clients_constraints_stays_theirs() -> None:
    with pytest.raises(grpc.aio.AioRpcError) as err:
        _plan(_RefusingMapper("constraints.allowed_grasp_types[0]"),
              instruction="grasp the mug to pour water")
    assert err.value.code() == grpc.StatusCode.INVALID_ARGUMENT


class _NoGrounding(_Perception):
    async def Ground(self, request, **_):
        self.ground_requests.append(request)
        raise _Unimplemented()


@pytest.mark.parametrize(("perception", "cgrs"), [(_Perception(object_cgrs=7), 7),
                                                  (_NoGrounding(), 0)])
def test_a_chosen_object_in_clutter_is_planned_on_its_own_cgrs(perception, cgrs) -> None:
    response, b = _plan(_Mapper(), perception=perception, mode=grasp_pb2.GRASP_MODE_CLUTTERED,
                        target=types_pb2.TargetSelector(instance_id=1))
    ground = b.perception.ground_requests[0]
    assert ground.target.instance_id == 1 and not ground.object_phrase
    sent = b.mapper.requests[0].interface.cgrs
    assert (sent.contact_points_m.shape[0] if sent.contact_points_m.shape else 0) == cgrs
    assert len(response.grasps) == 1 and "grounding" in response.timings.stage_ms


def test_clutter_without_a_chosen_object_asks_no_grounding() -> None:
    _, b = _plan(_Mapper(), perception=_Perception(object_cgrs=7),
                 mode=grasp_pb2.GRASP_MODE_CLUTTERED)
    assert b.perception.ground_requests == []
