"""FastAPI gateway: HTTP API, readiness over every backend, metrics, and the gRPC twin.

The gRPC ``GraspService`` server runs in the same event loop, started and stopped by the
lifespan, so one process serves HTTP 8080 and gRPC 50050 from the same orchestration code.
"""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator, Awaitable
from contextlib import asynccontextmanager
from typing import Annotated, Literal, Protocol, TypeVar
from urllib.parse import quote

import grpc
from fastapi import FastAPI, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse, Response
from grpc_health.v1 import health
from prometheus_client import make_asgi_app
from pydantic import ValidationError
from starlette.types import Receive, Scope, Send

from adavlg.codecs import plan_file_stem, plan_id_from_path, plan_path
from adavlg.v1 import grasp_pb2, grasp_pb2_grpc, mapper_pb2, reasoner_pb2
from services.gateway import schemas
from services.gateway.backends import Backends
from services.gateway.checks import rename_fields
from services.gateway.grpc_api import GraspServicer
from services.gateway.history import PlanRecord
from services.gateway.orchestrator import GraspPlanner
from services.gateway.problems import (
    PROBLEM_RESPONSES,
    RequestContextMiddleware,
    install_problem_handlers,
    problem_response,
)
from services.gateway.replay import HandModels, PlanRecorder, history_from_env, render_viewer
from services.gateway.uploads import request_from_form
from services.runtime.config import env_bool, env_float, env_int, listen_port
from services.runtime.errors import InvalidArgumentError, violations_from_rpc_error
from services.runtime.interceptors import REQUEST_ID_KEY, current_request_id
from services.runtime.logs import get_logger
from services.runtime.server import ServiceDefinition, create_server, set_health

_log = get_logger("adavlg.gateway")
_T = TypeVar("_T")
# How often a running plan checks whether its HTTP client is still there.
DISCONNECT_POLL_S = 0.05


class ClientGoneError(Exception):
    """The HTTP client hung up before its plan was done."""


class _Connection(Protocol):
    async def is_disconnected(self) -> bool: ...


async def unless_disconnected(request: _Connection, work: Awaitable[_T],
                              poll_s: float = DISCONNECT_POLL_S) -> _T:
    """``work``'s result, or ClientGoneError once the client has disconnected, with ``work``
    cancelled: its backend calls are cancelled with it, so a robot that gave up (a client
    timeout) does not leave a plan running that slows the next request down."""
    task = asyncio.ensure_future(work)
    try:
        while True:
            done, _ = await asyncio.wait({task}, timeout=poll_s)
            if done:
                return task.result()
            if await request.is_disconnected():
                raise ClientGoneError
    finally:
        if not task.done():
            task.cancel()
            await asyncio.gather(task, return_exceptions=True)


def _metadata() -> tuple[tuple[str, str], ...]:
    return ((REQUEST_ID_KEY, current_request_id()),)


class GatewayApp(FastAPI):
    """FastAPI with the request-context layer outside everything, the body limit included.

    FastAPI mounts its body limit outside user middleware, so a 413 would bypass request ids
    and problem+json; wrapping ``__call__`` puts our layer first.
    """

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        await RequestContextMiddleware(super().__call__)(scope, receive, send)


def create_app(*, backends: Backends | None = None, serve_grpc: bool | None = None,
               grpc_port: int | None = None) -> FastAPI:
    max_body = env_int("ADAVLG_GATEWAY_MAX_BODY_BYTES", 64 * 1024 * 1024)
    backend_timeout_s = env_float("ADAVLG_BACKEND_TIMEOUT_S", 10.0)
    serve_grpc = env_bool("ADAVLG_GATEWAY_SERVE_GRPC", True) if serve_grpc is None else serve_grpc

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        app.state.backends = backends or Backends.from_env()
        app.state.backends.open()
        app.state.planner = GraspPlanner(app.state.backends)
        app.state.recorder = PlanRecorder(app.state.planner, history_from_env())
        app.state.hand_models = HandModels()
        grpc_server = None
        if serve_grpc:
            defn = ServiceDefinition("gateway", GraspServicer(app.state.recorder),
                                     grasp_pb2_grpc.add_GraspServiceServicer_to_server)
            port = listen_port("gateway") if grpc_port is None else grpc_port
            grpc_server, grpc_health, bound = create_server(defn, port)
            await grpc_server.start()
            await set_health(grpc_health, [defn.full_name], serving=True)
            app.state.grpc_health = grpc_health
            app.state.grpc_port = bound
            _log.info("grpc listening", port=bound)
        try:
            yield
        finally:
            if grpc_server is not None:
                health_servicer: health.aio.HealthServicer = app.state.grpc_health
                await health_servicer.enter_graceful_shutdown()
                await grpc_server.stop(grace=2.0)
            await app.state.recorder.close()
            await app.state.backends.close()

    app = GatewayApp(
        title="adavlg gateway",
        version="1.0.0",
        summary="Adaptive vision-language grasping: executable grasps for any hand.",
        lifespan=lifespan,
        max_body_size=max_body,
    )
    install_problem_handlers(app)
    app.mount("/metrics", make_asgi_app())

    @app.get("/healthz", tags=["ops"])
    async def healthz() -> dict[str, str]:
        """Liveness: the gateway process answers."""
        return {"status": "ok"}

    @app.get("/readyz", tags=["ops"], responses={503: PROBLEM_RESPONSES[503]})
    async def readyz(request: Request) -> JSONResponse:
        """Readiness: every backend reports SERVING; 503 names the ones that do not."""
        statuses = await request.app.state.backends.health(timeout_s=1.0)
        down = sorted(name for name, status in statuses.items() if status != "SERVING")
        if down:
            return problem_response(503, f"backends not serving: {', '.join(down)}",
                                    instance="/readyz", down=down, backends=statuses)
        return JSONResponse({"status": "ready", "backends": statuses})

    @app.get("/v1/hands", tags=["hands"], responses={503: PROBLEM_RESPONSES[503]})
    async def list_hands(request: Request) -> list[schemas.HandOut]:
        """Every hand the mapper serves (built-in and user-registered)."""
        resp = await request.app.state.backends.mapper.ListHands(
            mapper_pb2.ListHandsRequest(), timeout=backend_timeout_s, metadata=_metadata())
        return [schemas.HandOut.from_proto(h) for h in resp.hands]

    @app.get("/v1/hands/{name}", tags=["hands"],
             responses={404: PROBLEM_RESPONSES[404], 503: PROBLEM_RESPONSES[503]})
    async def get_hand(name: str, request: Request) -> schemas.HandDetailOut:
        """One hand: its joints, grasp types, URDF and spec."""
        resp = await request.app.state.backends.mapper.GetHand(
            mapper_pb2.GetHandRequest(name=name), timeout=backend_timeout_s, metadata=_metadata())
        return schemas.HandDetailOut.from_get_hand(resp)

    @app.get("/v1/grasp-types", tags=["hands"], responses={503: PROBLEM_RESPONSES[503]})
    async def grasp_types(request: Request) -> list[schemas.GraspTypeUsage]:
        """Every grasp type (Feix taxonomy) and the hands that implement it."""
        resp = await request.app.state.backends.mapper.ListHands(
            mapper_pb2.ListHandsRequest(), timeout=backend_timeout_s, metadata=_metadata())
        return schemas.grasp_type_usage(resp.hands)

    @app.post("/v1/knowledge", tags=["knowledge"], status_code=201,
              responses={code: PROBLEM_RESPONSES[code] for code in (413, 422, 503)})
    async def add_knowledge(body: schemas.KnowledgeIn,
                            request: Request) -> schemas.KnowledgeAddedOut:
        """Add grasp-taxonomy or grasp-example records to the reasoner's store (persisted; a
        record whose id exists replaces it). All or nothing: a bad record is a 422 naming it,
        and nothing is stored."""
        resp = await request.app.state.backends.reasoner.AddKnowledge(
            body.to_proto(), timeout=backend_timeout_s, metadata=_metadata())
        return schemas.KnowledgeAddedOut(request_id=current_request_id(), ids=list(resp.ids),
                                         total_records=resp.total_records)

    @app.get("/v1/knowledge", tags=["knowledge"],
             responses={code: PROBLEM_RESPONSES[code] for code in (422, 503)})
    async def search_knowledge(
            request: Request, query: Annotated[str, Query(min_length=1, max_length=2000)],
            kind: Literal["any", "grasp_type", "grasp_example"] = "any",
            top_k: Annotated[int, Query(ge=1, le=100)] = 5) -> schemas.KnowledgeSearchOut:
        """The records most similar to ``query`` (cosine over MiniLM embeddings), best first."""
        kinds = {"any": reasoner_pb2.KNOWLEDGE_KIND_UNSPECIFIED,
                 "grasp_type": reasoner_pb2.KNOWLEDGE_KIND_GRASP_TYPE,
                 "grasp_example": reasoner_pb2.KNOWLEDGE_KIND_GRASP_EXAMPLE}
        resp = await request.app.state.backends.reasoner.SearchKnowledge(
            reasoner_pb2.SearchKnowledgeRequest(query=query, kind=kinds[kind], top_k=top_k),
            timeout=backend_timeout_s, metadata=_metadata())
        return schemas.KnowledgeSearchOut(request_id=current_request_id(), hits=[
            schemas.KnowledgeHitOut(record=schemas.KnowledgeRecordIn.from_proto(h.record),
                                    similarity=h.similarity) for h in resp.hits])

    plan_schema = schemas.PlanGraspIn.model_json_schema(
        ref_template="#/components/schemas/{model}")
    plan_defs = plan_schema.pop("$defs", {})
    plan_body = {"requestBody": {"required": True, "content": {
        "application/json": {"schema": plan_schema},
        "multipart/form-data": {"schema": {"type": "object", "required": ["request"],
                                           "properties": {
            "request": {"type": "string", "description": "PlanGraspIn as JSON"},
            "color_0": {"type": "string", "format": "binary", "description": "PNG/JPEG"},
            "depth_0": {"type": "string", "format": "binary",
                        "description": ".npy float32 m / uint16 mm, or 16-bit PNG in mm"},
            "mask_0": {"type": "string", "format": "binary"},
            "arrays": {"type": "string", "format": "binary",
                       "description": ".npz with depth_{i}, rgb_{i}, mask_{i}"}}}}}}}

    @app.post("/v1/grasps", tags=["grasps"], openapi_extra=plan_body,
              responses={code: PROBLEM_RESPONSES[code] for code in (404, 413, 422, 501, 503, 504)})
    async def plan_grasps(request: Request) -> schemas.PlanGraspOut:
        """Plan ranked, executable grasps for a hand.

        Modes: ``interface`` (object cloud + CGRs) and ``cluttered`` (calibrated RGB-D views,
        optionally a target instance or pixel). JSON bodies carry arrays as nested lists or
        packed base64; multipart bodies carry a JSON ``request`` part plus image/array files.
        """
        ctype = request.headers.get("content-type", "")
        renames: dict[str, str] = {}
        if ctype.startswith("multipart/form-data"):
            async with request.form() as form:
                proto, renames = await request_from_form(form)
        elif ctype.startswith("application/json") or not ctype:
            try:
                body = schemas.PlanGraspIn.model_validate_json(await request.body())
            except ValidationError as exc:
                raise RequestValidationError(exc.errors()) from exc
            proto = body.to_proto()
        else:
            return problem_response(415, f"unsupported content-type {ctype!r}; send JSON or "
                                    "multipart/form-data", instance="/v1/grasps")
        try:
            response = await unless_disconnected(request, request.app.state.recorder.plan(proto))
        except ClientGoneError:
            _log.info("client disconnected; plan cancelled", request_id=current_request_id())
            return problem_response(499, "the client disconnected before the plan was done",
                                    instance="/v1/grasps")
        except (InvalidArgumentError, grpc.aio.AioRpcError) as exc:
            violations = (exc.violations if isinstance(exc, InvalidArgumentError)
                          else violations_from_rpc_error(exc))
            # A view field filled from an uploaded part is named as that part.
            renamed = rename_fields(violations, renames, collapse=True)
            if renamed == violations:
                raise
            raise InvalidArgumentError(renamed) from exc
        plan = schemas.PlanGraspOut.from_proto(response)
        if request.app.state.recorder.history is None:
            return plan
        # Where the kept plan and its viewer are (RFC 8288 links).
        base = plan_path(response.request_id)
        return JSONResponse(plan.model_dump(mode="json"), headers={
            "content-location": base, "link": f'<{base}/viewer>; rel="alternate"; '
                                              'type="text/html"'})

    async def kept(request: Request, top: int = 5) -> Response:
        """A kept plan, its request or its viewer. The id and the view are read from the raw
        path: an id may hold "/" (sent as %2F), which the decoded path cannot tell from a
        "/viewer" suffix, so every /v1/grasps/... route comes here."""
        raw = request.scope.get("raw_path") or request.url.path.encode()
        request_id, view = plan_id_from_path(raw.decode("latin-1"))
        record = await request.app.state.recorder.require(request_id)
        if view == "viewer":
            return await viewer_page(request, record, top)
        if view == "request":
            return Response(record.request_pb, media_type="application/x-protobuf", headers={
                "content-disposition":
                    f'attachment; filename="{plan_file_stem(record.request_id)}.binpb"'})
        headers = {"x-adavlg-hand": quote(record.hand, safe="")}  # a header is Latin-1 only
        if "application/x-protobuf" in request.headers.get("accept", ""):
            return Response(record.response_pb, media_type="application/x-protobuf",
                            headers=headers)
        plan = schemas.PlanGraspOut.from_proto(
            grasp_pb2.PlanGraspResponse.FromString(record.response_pb))
        return JSONResponse(plan.model_dump(mode="json"), headers=headers)

    async def viewer_page(request: Request, record: PlanRecord, top: int) -> HTMLResponse:
        model, note = None, ""
        try:
            hand = await request.app.state.backends.mapper.GetHand(
                mapper_pb2.GetHandRequest(name=record.hand), timeout=backend_timeout_s,
                metadata=_metadata())
        except grpc.aio.AioRpcError as exc:
            note = f"hand not drawn: the mapper answered {exc.code().name} ({exc.details()})"
        else:
            try:
                model = await asyncio.to_thread(request.app.state.hand_models.get, hand.urdf,
                                                hand.spec_yaml)
            except ValueError as exc:  # HandSpecError; services.hands would load torch here
                note = f"hand not drawn: its files do not build a model ({exc})"
        page = await asyncio.to_thread(render_viewer, record, model, top, note)
        return HTMLResponse(page)

    @app.get("/v1/grasps", tags=["grasps"])
    async def recent_plans(request: Request,
                           limit: Annotated[int, Query(ge=1, le=1000)] = 20,
                           ) -> list[schemas.PlanSummaryOut]:
        """The newest kept plans first (empty when the history is off)."""
        kept_plans = await request.app.state.recorder.recent(limit)
        return [schemas.PlanSummaryOut.from_summary(k) for k in kept_plans]

    # The suffixed routes come first, so a literal ".../viewer" is not read as an id; which
    # resource is served is decided by `kept` from the raw path all the same.
    @app.get("/v1/grasps/{request_id:path}/request", tags=["grasps"],
             response_class=Response, responses={
                 200: {"content": {"application/x-protobuf": {}},
                       "description": "adavlg.v1.PlanGraspRequest, binary protobuf"},
                 404: PROBLEM_RESPONSES[404]})
    async def get_plan_request(request_id: str, request: Request) -> Response:
        """The request of a kept plan as the gateway received it (binary
        ``adavlg.v1.PlanGraspRequest``), to replay or debug it. Percent-encode the id whole
        ("/" as %2F, "." as %2E)."""
        return await kept(request)

    @app.get("/v1/grasps/{request_id:path}/viewer", tags=["grasps"], response_class=HTMLResponse,
             responses={404: PROBLEM_RESPONSES[404]})
    async def view_plan(request_id: str, request: Request,
                        top: Annotated[int, Query(ge=1, le=64)] = 5) -> Response:
        """A self-contained 3-D page of a kept plan: the scene cloud, the target, and the best
        ``top`` grasps with the hand drawn at its pose (works offline, from disk too)."""
        return await kept(request, top)

    @app.get("/v1/grasps/{request_id:path}", tags=["grasps"], response_model=schemas.PlanGraspOut,
             responses={200: {"content": {"application/x-protobuf": {}}, "description": (
                 "JSON as POST /v1/grasps answers, or with Accept: application/x-protobuf "
                 "the binary adavlg.v1.PlanGraspResponse")}, 404: PROBLEM_RESPONSES[404]})
    async def get_plan(request_id: str, request: Request) -> Response:
        """A kept plan, exactly as it was answered (the hand, percent-encoded, in header
        ``x-adavlg-hand``)."""
        return await kept(request)

    default_openapi = app.openapi

    def openapi() -> dict:
        # The hand-written request body references models FastAPI did not collect itself.
        if app.openapi_schema is None:
            spec = default_openapi()
            spec.setdefault("components", {}).setdefault("schemas", {}).update(
                {**plan_defs, "PlanGraspIn": plan_schema})
            app.openapi_schema = spec
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    return app



