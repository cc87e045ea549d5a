"""Composition of the priors and the base policy per mode (paper eq. prior_tau_composition).

Shared by the HTTP API and the gRPC ``GraspService``: both build a ``PlanGraspRequest`` and call
``GraspPlanner.plan``. Every backend call carries the request id and the remaining deadline.
"""

from __future__ import annotations

import asyncio
import json
import time
from pathlib import Path

import grpc
import numpy as np

from adavlg.codecs import from_ndarray, is_set
from adavlg.v1 import grasp_pb2, mapper_pb2, perception_pb2, reasoner_pb2, scorer_pb2, types_pb2
from services.gateway import checks, compose
from services.gateway.backends import Backends
from services.gateway.history import SceneSnapshot
from services.runtime.config import ConfigError, env_float, env_int, env_str
from services.runtime.errors import (
    InvalidArgumentError,
    ServiceError,
    violations_from_rpc_error,
)
from services.runtime.interceptors import REQUEST_ID_KEY, current_request_id
from services.runtime.logs import get_logger

_log = get_logger("adavlg.gateway")

MAX_INSTRUCTION_CHARS = 2_000
STABLE_BETA = 0.5  # the scorer's threshold: a grasp above it is predicted to hold


# Robust re-ranking defaults (see GraspPlanner): off until validation clutter says otherwise
# (docs/results/robust_ranking.md).
ROBUST_TOP = 0
ROBUST_STEP_M = 0.003
TYPE_PRIORS_PATH = Path(__file__).with_name("type_priors.json")
SCORER_RANKINGS = ("scorer_type_prior", "scorer")


def load_type_priors(path: Path | None = None) -> dict[str, dict[str, float]]:
    """Per-hand grasp-type priors written by `adavlg bench type-priors` (training split)."""
    path = Path(env_str("ADAVLG_TYPE_PRIORS", str(path or TYPE_PRIORS_PATH)))
    if not path.is_file():
        return {}
    doc = json.loads(path.read_text())
    return {hand: {t: float(v) for t, v in d["priors"].items()}
            for hand, d in doc.get("hands", {}).items()}


class Deadline:
    """A request's time budget, split across stages."""

    def __init__(self, budget_s: float) -> None:
        self._end = time.monotonic() + budget_s

    def remaining(self, floor_s: float = 0.05) -> float:
        return max(self._end - time.monotonic(), floor_s)


def internal_interface_error(exc: grpc.aio.AioRpcError) -> bool:
    """An INVALID_ARGUMENT whose every violation names the grasp interface (which the gateway
    built), none the client's own fields (constraints, hand)."""
    if exc.code() != grpc.StatusCode.INVALID_ARGUMENT:
        return False
    fields = [v.field for v in violations_from_rpc_error(exc)]
    return bool(fields) and all(f.startswith("interface.") for f in fields)


class GraspPlanner:
    def __init__(self, backends: Backends) -> None:
        self.backends = backends
        self.budget_s = env_float("ADAVLG_GATEWAY_TIMEOUT_S", 30.0)
        self.scorer_budget_s = env_float("ADAVLG_SCORER_TIMEOUT_S", 10.0)
        self.type_priors = load_type_priors()
        # "scorer_type_prior" (default): beta > 0.5 first, each group by beta x type prior
        # (for hands with a measured prior); "scorer": by beta alone. Chosen on validation
        # clutter scenes, 240 trials each: 76.7 % vs 72.5 % (beta alone) vs 70.8 % (no scorer)
        # with the grasp-frame model (75.0 / 71.3 % with the one before).
        self.scorer_ranking = env_str("ADAVLG_GATEWAY_SCORER_RANKING", "scorer_type_prior")
        if self.scorer_ranking not in SCORER_RANKINGS:  # a typo would rank silently otherwise
            raise ConfigError(f"ADAVLG_GATEWAY_SCORER_RANKING={self.scorer_ranking!r}: must be "
                              f"one of {', '.join(SCORER_RANKINGS)}")
        self.candidate_pool = env_int("ADAVLG_GATEWAY_CANDIDATE_POOL", 512)
        self.default_candidates = env_int("ADAVLG_GATEWAY_MAX_GRASPS", 64)
        # Robust re-ranking: the first `robust_top` candidates are scored again at their base
        # pose shifted by +-robust_step_m along world x, y, z and re-ordered by the mean beta
        # (a grasp whose neighbourhood also holds survives perception and execution error).
        self.robust_top = env_int("ADAVLG_GATEWAY_ROBUST_TOP", ROBUST_TOP)
        self.robust_step_m = env_float("ADAVLG_GATEWAY_ROBUST_STEP_M", ROBUST_STEP_M)
        # Hands the mapper confirmed, so cluttered mode refuses an unknown one before perception.
        self.known_hands: set[str] = set()

    @staticmethod
    def metadata() -> tuple[tuple[str, str], ...]:
        return ((REQUEST_ID_KEY, current_request_id()),)

    async def plan(self, request: grasp_pb2.PlanGraspRequest) -> grasp_pb2.PlanGraspResponse:
        return (await self.plan_with_scene(request))[0]

    async def plan_with_scene(self, request: grasp_pb2.PlanGraspRequest,
                              ) -> tuple[grasp_pb2.PlanGraspResponse, SceneSnapshot]:
        """The plan, and the points it was made on (what the plan history keeps)."""
        started = time.perf_counter()
        deadline = Deadline(self.budget_s)
        if not request.hand:
            raise InvalidArgumentError.single("hand", "required (see GET /v1/hands)")
        mode = request.mode or grasp_pb2.GRASP_MODE_INTERFACE
        if mode not in checks.MODE_NAMES:
            raise InvalidArgumentError.single("mode", f"unknown mode {mode}")
        checks.check_enums(request)
        checks.check_mode_fields(request, mode)
        if mode == grasp_pb2.GRASP_MODE_INTERFACE:
            table_z_m = request.table_z_m if request.HasField("table_z_m") else None
            response, stats = await self._base_policy(
                request, request.interface, request.scene_points_m, table_z_m, deadline,
                object_field="interface.object")
            if not response.grasps:
                response.empty_reason = self._empty_reason(
                    request, request.interface, stats, "interface.cgrs is empty",
                    f"the table (table_z_m {table_z_m} m) or the scene points"
                    if table_z_m is not None else "the scene points")
            scene = compose.interface_snapshot(request.interface.object, request.scene_points_m)
        elif mode == grasp_pb2.GRASP_MODE_FUNCTIONAL:
            response, scene = await self._functional(request, deadline)
        else:
            response, scene = await self._cluttered(request, deadline)
        response.mode = mode
        response.request_id = current_request_id()
        response.timings.total_ms = (time.perf_counter() - started) * 1000
        return response, scene

    async def _cluttered(self, request: grasp_pb2.PlanGraspRequest, deadline: Deadline,
                         ) -> tuple[grasp_pb2.PlanGraspResponse, SceneSnapshot]:
        """M_s then the base policy: views -> scene -> target interface -> hand grasps."""
        if not request.views:
            raise InvalidArgumentError.single("views", "mode 'cluttered' needs camera views")
        scene, perception_ms = await self._perceive(request, deadline)
        if scene.empty_reason:
            return self._empty_scene(request, scene, perception_ms)
        points = from_ndarray(scene.points_m, "perception.points_m", shape=(None, 3))
        normals = from_ndarray(scene.normals, "perception.normals", shape=(None, 3))
        ids = from_ndarray(scene.instance_ids, "perception.instance_ids")
        targets = compose.select_instances(request, scene, points, ids)
        iface = compose.slice_interface(scene, points, normals, ids, targets)
        objects = compose.instance_objects(points, normals, ids, targets)
        grounding_ms = None
        if request.HasField("target") and len(targets) == 1:
            # The client chose the object: its own, denser CGRs (a scene's seeds are shared
            # by all its objects).
            t0 = time.perf_counter()
            own = await self._instance_cgrs(scene.scene_id, targets[0], deadline)
            grounding_ms = (time.perf_counter() - t0) * 1000
            if own is not None:
                iface.cgrs.CopyFrom(own)
        response, stats = await self._base_policy(request, iface, scene.points_m,
                                                  scene.table_z_m, deadline, objects)
        if grounding_ms is not None:
            response.timings.stage_ms["grounding"] = grounding_ms
        response.scene_id = scene.scene_id
        if len(targets) == 1:
            response.target.instance_id = targets[0]
        if not response.grasps:
            response.empty_reason = "on the selected object(s): " + self._empty_reason(
                request, iface, stats, "perception found none", "the table or other objects")
        response.timings.stage_ms["perception"] = perception_ms
        for name, ms in scene.timings.stage_ms.items():
            response.timings.stage_ms[f"perception.{name}"] = ms
        return response, compose.perceived_snapshot(
            scene, compose.highlighted_instances(targets, response.grasps))

    async def _instance_cgrs(self, scene_id: str, instance_id: int, deadline: Deadline,
                             ) -> types_pb2.ContactGraspArray | None:
        """CGRs sampled on one instance alone (perception's Ground); None when perception
        runs without grounding (its scene CGRs then serve)."""
        request = perception_pb2.GroundRequest(scene_id=scene_id)
        request.target.instance_id = instance_id
        try:
            grounded = await self.backends.perception.Ground(
                request, timeout=deadline.remaining(), metadata=self.metadata())
        except grpc.aio.AioRpcError as exc:
            if exc.code() != grpc.StatusCode.UNIMPLEMENTED:
                raise
            return None
        return grounded.object_cgrs if is_set(grounded.object_cgrs.widths_m) else None

    async def _perceive(self, request: grasp_pb2.PlanGraspRequest, deadline: Deadline,
                        ) -> tuple[perception_pb2.PerceiveResponse, float]:
        """The request's views perceived (after what can be refused without perception), and
        the milliseconds it took."""
        checks.check_target(request)
        await self._check_hand(request.hand, deadline)
        perceive = perception_pb2.PerceiveRequest(views=request.views)
        if request.HasField("workspace"):
            perceive.workspace.CopyFrom(request.workspace)
        t0 = time.perf_counter()
        scene = await self.backends.perception.Perceive(perceive, timeout=deadline.remaining(),
                                                        metadata=self.metadata())
        return scene, (time.perf_counter() - t0) * 1000

    @staticmethod
    def _empty_scene(request: grasp_pb2.PlanGraspRequest,
                     scene: perception_pb2.PerceiveResponse, perception_ms: float,
                     ) -> tuple[grasp_pb2.PlanGraspResponse, SceneSnapshot]:
        """The answer when perception found nothing to grasp (it says why)."""
        response = grasp_pb2.PlanGraspResponse(
            ranking=types_pb2.RANKING_CGR_PROBABILITY,
            empty_reason=scene.empty_reason + checks.unmatched_target(request))
        response.timings.stage_ms["perception"] = perception_ms
        return response, compose.perceived_snapshot(scene, ())

    async def _functional(self, request: grasp_pb2.PlanGraspRequest, deadline: Deadline,
                          ) -> tuple[grasp_pb2.PlanGraspResponse, SceneSnapshot]:
        """M_c o M_s then the base policy: views -> scene -> reasoner (object, part, types)
        -> grounding (instance, functional CGRs A^O) -> hand grasps of those types."""
        if not request.views:
            raise InvalidArgumentError.single("views", "mode 'functional' needs camera views")
        instruction = " ".join(request.instruction.split())
        if not instruction:
            raise InvalidArgumentError.single("instruction", "mode 'functional' needs an "
                                              "instruction, e.g. 'grasp the mug to pour water'")
        if len(instruction) > MAX_INSTRUCTION_CHARS:
            raise InvalidArgumentError.single("instruction",
                                              f"longer than {MAX_INSTRUCTION_CHARS} characters")
        scene, perception_ms = await self._perceive(request, deadline)
        if scene.empty_reason:
            return self._empty_scene(request, scene, perception_ms)
        stage_ms = {"perception": perception_ms}
        # Perception's labels and the categories each instance may also be: an instruction
        # naming a misread object ("the cup", read as a box) then names a candidate, and
        # grounding finds it by its whole category distribution.
        labels = sorted({name for i in scene.instances
                         for name in (i.label, *i.alternative_labels) if name})
        t0 = time.perf_counter()
        inferred = await self.backends.reasoner.Infer(
            reasoner_pb2.InferRequest(instruction=instruction, hand=request.hand,
                                      object_candidates=labels,
                                      backend=request.reasoner_backend),
            timeout=deadline.remaining(), metadata=self.metadata())
        stage_ms["reasoner"] = (time.perf_counter() - t0) * 1000
        ground_request = perception_pb2.GroundRequest(
            scene_id=scene.scene_id, object_phrase=inferred.target_object,
            part_phrase=inferred.functional_part)
        if request.HasField("target"):  # the client's choice of object beats the phrase
            points = from_ndarray(scene.points_m, "perception.points_m", shape=(None, 3))
            ids = from_ndarray(scene.instance_ids, "perception.instance_ids")
            chosen = compose.select_instances(request, scene, points, ids)
            ground_request.target.instance_id = chosen[0]
        t0 = time.perf_counter()
        grounded = await self.backends.perception.Ground(
            ground_request, timeout=deadline.remaining(), metadata=self.metadata())
        stage_ms["grounding"] = (time.perf_counter() - t0) * 1000
        allowed = list(request.constraints.grasp_types)
        types = [t for t in inferred.grasp_types if not allowed or t in allowed] or allowed
        part_iface = types_pb2.GraspInterface()
        part_iface.CopyFrom(grounded.interface)
        objects = {grounded.instance_id: grounded.interface.object}
        # Functional first: the inferred types on the part. If nothing is executable there,
        # every allowed type on the part, then the whole object (its scene CGRs), so the
        # robot still gets the object; which plan was made is said in a step.
        attempts = [(part_iface, types, "")]
        if types != allowed:
            attempts.append((part_iface, allowed, "every allowed type on the part"))
        part_name = grounded.part or inferred.functional_part
        if part_name:
            points = from_ndarray(scene.points_m, "perception.points_m", shape=(None, 3))
            normals = from_ndarray(scene.normals, "perception.normals", shape=(None, 3))
            ids = from_ndarray(scene.instance_ids, "perception.instance_ids")
            whole = compose.slice_interface(scene, points, normals, ids, [grounded.instance_id])
            whole.object.CopyFrom(grounded.interface.object)
            if is_set(grounded.object_cgrs.widths_m):  # the instance's own, denser CGRs
                whole.cgrs.CopyFrom(grounded.object_cgrs)
            attempts.append((whole, types, "the inferred types anywhere on the object"))
            if types != allowed:
                attempts.append((whole, allowed, "every allowed type anywhere on the object"))
        # The first attempt whose best grasp the scorer predicts stable (beta > 0.5) is
        # planned; none: the one whose best grasp is likeliest to hold (the earlier on a tie),
        # since a grasp on the part that drops serves no task. Without a scorer, the first
        # with grasps. What each skipped attempt lacked is said in a step.
        tried: dict[str, float] = {}
        lacked: list[str] = []
        best_unstable: tuple[float, tuple] | None = None
        chosen = plan = refused = None
        for k, (iface, grasp_types, plan_how) in enumerate(attempts):
            iface.grasp_types[:] = grasp_types
            try:
                response, stats = await self._base_policy(request, iface, scene.points_m,
                                                          scene.table_z_m, deadline, objects)
            except grpc.aio.AioRpcError as exc:
                if not internal_interface_error(exc):
                    raise  # e.g. the client's constraints: theirs to fix
                # The interface is the gateway's own (grounding's CGRs): a defect here, not
                # the client's input. Logged; the next attempt may still plan.
                _log.error("functional attempt refused", attempt=k + 1, details=exc.details(),
                           request_id=current_request_id())
                refused = exc
                lacked.append(f"refused by the mapper ({exc.details()})")
                continue
            plan = (k, response, stats, iface, plan_how)
            scored = response.ranking in (types_pb2.RANKING_SCORER,
                                          types_pb2.RANKING_SCORER_TYPE_PRIOR)
            best_beta = max((g.score for g in response.grasps), default=0.0)
            if response.grasps and (not scored or best_beta > STABLE_BETA):
                chosen = plan
                break
            if response.grasps and (best_unstable is None or best_beta > best_unstable[0]):
                best_unstable = (best_beta, plan)
            lacked.append(f"none predicted stable (best beta {best_beta:.2f})"
                          if response.grasps else "no executable grasp")
            for name, ms in response.timings.stage_ms.items():
                tried[f"{name}.attempt_{k + 1}"] = ms
        final = chosen or (best_unstable[1] if best_unstable else plan)
        if final is None:
            assert refused is not None
            raise ServiceError(f"every functional plan's interface was refused by the mapper; "
                                f"the last: {refused.details()}") from refused
        k, response, stats, iface, how = final
        response.timings.stage_ms.update(
            {n: ms for n, ms in tried.items() if not n.endswith(f".attempt_{k + 1}")})
        fallback = ""
        if chosen is None and response.grasps:
            fallback = (f"no attempt has a grasp predicted stable ({'; '.join(lacked)}); "
                        f"planned the likeliest to hold: {how or 'the inferred types on the '}"
                        f"{'' if how else part_name or 'object'}")
        elif k > 0:
            fallback = (f"{', '.join(types) or 'any type'} on the {part_name or 'object'}: "
                        f"{lacked[0]}; planned with {how}")
        response.scene_id = scene.scene_id
        target = response.target
        target.instance_id = grounded.instance_id
        target.object = inferred.target_object
        target.functional_part = grounded.part or inferred.functional_part
        target.grasp_types[:] = types  # as inferred (the steps say when a plan used others)
        target.steps.extend(inferred.steps)
        if grounded.note or fallback:
            target.steps.add(name="grounding", answer="; ".join(
                n for n in (grounded.note, fallback) if n), confidence=grounded.confidence)
        target.confidence = min(inferred.confidence, grounded.confidence)
        if not response.grasps:
            response.empty_reason = (
                f"on the {inferred.target_object} (instance {grounded.instance_id}): "
                + self._empty_reason(request, iface, stats, "grounding kept none on the part",
                                     "the table or other objects"))
        response.timings.stage_ms.update(stage_ms)
        for name, ms in scene.timings.stage_ms.items():
            response.timings.stage_ms[f"perception.{name}"] = ms
        return response, compose.perceived_snapshot(scene, [grounded.instance_id])

    async def _base_policy(self, request: grasp_pb2.PlanGraspRequest,
                           interface: types_pb2.GraspInterface, scene_points_m: types_pb2.NdArray,
                           table_z_m: float | None, deadline: Deadline,
                           objects: dict[int, types_pb2.ObjectGeometry] | None = None,
                           object_field: str | None = None,
                           ) -> tuple[grasp_pb2.PlanGraspResponse, mapper_pb2.MapStats]:
        """Mapper then scorer on one grasp interface. ``objects``: each instance's own
        geometry, when the interface spans several (the scorer then judges every candidate
        against the instance it was planned on). ``object_field``: where the client sent the
        object (the scorer's ``object.*`` violations are renamed to it)."""
        map_request = mapper_pb2.MapRequest(
            hand=request.hand, interface=interface, scene_points_m=scene_points_m,
            constraints=request.constraints)
        # Rank a larger pool than the client asked for: the ranking below (scorer or type
        # prior) reorders what the mapper sorted by CGR probability alone.
        wanted = request.constraints.max_candidates or self.default_candidates
        map_request.constraints.max_candidates = max(wanted, self.candidate_pool)
        if table_z_m is not None:
            map_request.table_z_m = table_z_m
        t0 = time.perf_counter()
        mapped = await self.backends.mapper.Map(map_request, timeout=deadline.remaining(),
                                                metadata=self.metadata())
        stage_ms = {"mapper": (time.perf_counter() - t0) * 1000}
        grasps = list(mapped.grasps)
        ranking, model = types_pb2.RANKING_CGR_PROBABILITY, ""
        if grasps:
            t0 = time.perf_counter()
            try:
                ranking, grasps, model = await self._rank(request.hand, interface.object,
                                                          grasps, deadline, objects)
            except grpc.aio.AioRpcError as exc:
                if object_field is None or exc.code() != grpc.StatusCode.INVALID_ARGUMENT:
                    raise
                raise InvalidArgumentError(checks.rename_fields(
                    violations_from_rpc_error(exc), {"object": object_field})) from exc
            grasps = grasps[:wanted]
            stage_ms["scorer"] = (time.perf_counter() - t0) * 1000
        response = grasp_pb2.PlanGraspResponse(
            grasps=grasps, ranking=ranking, scorer_model_version=model,
            candidates_generated=mapped.stats.generated,
            candidates_rejected=mapped.stats.rejected_collision
            + mapped.stats.rejected_constraints)
        response.timings.stage_ms.update(stage_ms)
        return response, mapped.stats

    @staticmethod
    def _empty_reason(request: grasp_pb2.PlanGraspRequest, iface: types_pb2.GraspInterface,
                      stats: mapper_pb2.MapStats, cgr_source: str, obstacles: str) -> str:
        return checks.empty_reason(
            hand=request.hand, n_cgrs=checks.n_cgrs(iface), cgr_source=cgr_source,
            interface_types=iface.grasp_types, constraint_types=request.constraints.grasp_types,
            stats=stats, obstacles=obstacles)

    async def _check_hand(self, hand: str, deadline: Deadline) -> None:
        """NOT_FOUND (the mapper's own error) for an unknown hand, before a perception is
        spent on it; a hand once confirmed is not asked again."""
        if hand in self.known_hands:
            return
        await self.backends.mapper.GetHand(mapper_pb2.GetHandRequest(name=hand),
                                           timeout=deadline.remaining(), metadata=self.metadata())
        self.known_hands.add(hand)

    def _rank_without_scorer(self, hand: str, grasps: list[types_pb2.HandGrasp],
                             ) -> tuple[int, list[types_pb2.HandGrasp]]:
        """CGR probability x measured type prior when the hand has one, else CGR probability
        (the mapper's own order)."""
        priors = self.type_priors.get(hand)
        if not priors:
            return types_pb2.RANKING_CGR_PROBABILITY, grasps
        for g in grasps:
            g.score = g.score * priors.get(g.grasp_type, 0.5)
        # Stable sort keeps the mapper's tie-breaks (depth, width room) among equal scores;
        # shallower fallback grasps stay behind regular ones, as the mapper ordered them.
        grasps.sort(key=lambda g: (g.depth_offset_m < 0, -g.score))
        return types_pb2.RANKING_CGR_TYPE_PRIOR, grasps

    async def _rank(self, hand: str, obj: types_pb2.ObjectGeometry,
                    grasps: list[types_pb2.HandGrasp], deadline: Deadline,
                    objects: dict[int, types_pb2.ObjectGeometry] | None = None,
                    ) -> tuple[int, list[types_pb2.HandGrasp], str]:
        """Rank by the scorer's beta (beta > 0.5 first); fall back to CGR probability order.
        Also returns the scorer's model version ("" when it did not score).

        Candidates are scored per instance against that instance's geometry in ``objects``
        (one Score call each, concurrently), the rest against ``obj``. The mapper already
        returns candidates by CGR probability, so the fallback keeps them. With ``robust_top``,
        the leading candidates are then re-ordered among themselves by their mean beta over
        the pose and its small shifts (their score becomes that mean).
        """
        objects = objects or {}
        try:
            beta, contacts, model = await self._score(hand, obj, grasps, deadline, objects)
        except grpc.aio.AioRpcError as exc:
            if exc.code() in (grpc.StatusCode.UNIMPLEMENTED, grpc.StatusCode.UNAVAILABLE,
                              grpc.StatusCode.DEADLINE_EXCEEDED):
                return (*self._rank_without_scorer(hand, grasps), "")
            raise
        for g, b, c in zip(grasps, beta, contacts, strict=True):
            g.score = float(b)
            g.contact_count = int(c)
        priors = self.type_priors.get(hand) if self.scorer_ranking == "scorer_type_prior" else None
        ranking = types_pb2.RANKING_SCORER_TYPE_PRIOR if priors else types_pb2.RANKING_SCORER

        def key(g: types_pb2.HandGrasp) -> tuple[bool, float]:
            # beta says whether a grasp holds under perturbation (and saturates near 1 for
            # many); the type prior how often grasps of its type survived the whole lift in
            # clutter. Stable grasps (beta > 0.5) lead either way.
            return g.score <= 0.5, -g.score * (priors.get(g.grasp_type, 0.5) if priors else 1.0)

        grasps.sort(key=key)
        top = grasps[:self.robust_top]
        if top:
            shifts = compose.axis_shifts_m(self.robust_step_m)
            try:
                shifted, _, _ = await self._score(hand, obj, compose.shifted_grasps(top, shifts),
                                                  deadline, objects)
            except grpc.aio.AioRpcError as exc:
                if exc.code() not in (grpc.StatusCode.UNAVAILABLE,
                                      grpc.StatusCode.DEADLINE_EXCEEDED):
                    raise
                return ranking, grasps, model  # point beta: still a scorer ranking
            mean = (np.array([g.score for g in top]) + shifted.reshape(len(top), -1).sum(1)) / (
                1 + len(shifts))
            for g, b in zip(top, mean, strict=True):
                g.score = float(b)
            grasps[:len(top)] = sorted(top, key=key)
        return ranking, grasps, model

    async def _score(self, hand: str, obj: types_pb2.ObjectGeometry,
                     grasps: list[types_pb2.HandGrasp], deadline: Deadline,
                     objects: dict[int, types_pb2.ObjectGeometry],
                     ) -> tuple[np.ndarray, np.ndarray, str]:
        """beta and contact count per candidate (request order), each instance's candidates
        scored against that instance's geometry (one Score call each, concurrently), and the
        scorer's model version."""
        groups = compose.group_by_instance(
            np.array([g.source.instance_id for g in grasps], np.int64), set(objects))
        timeout = min(deadline.remaining(), self.scorer_budget_s)
        answers = await asyncio.gather(*(
            self.backends.scorer.Score(
                scorer_pb2.ScoreRequest(hand=hand, object=objects.get(inst, obj),
                                        candidates=[grasps[i] for i in idx]),
                timeout=timeout, metadata=self.metadata())
            for inst, idx in groups.items()))
        beta = np.zeros(len(grasps), np.float32)
        contacts = np.zeros(len(grasps), np.int64)
        for idx, scored in zip(groups.values(), answers, strict=True):
            beta[idx] = from_ndarray(scored.stability, "scorer.stability", shape=(len(idx),))
            contacts[idx] = from_ndarray(scored.contact_counts, "scorer.contact_counts",
                                         shape=(len(idx),))
        return beta, contacts, answers[0].model_version if answers else ""
