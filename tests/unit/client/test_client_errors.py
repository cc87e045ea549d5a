"""Every way a call can fail reaches the robot as ``AdavlgError`` with one clear line: the
gateway not answering (naming the address), a deadline, a proxy's non-JSON page, a problem
document, and a gRPC status with ``BadRequest`` field violations."""

from __future__ import annotations

import socket
from collections.abc import Callable, Iterator
from concurrent import futures

import grpc
import httpx
import numpy as np
import pytest
from google.protobuf import any_pb2
from google.rpc import code_pb2, error_details_pb2, status_pb2

from adavlg.client import (
    AdavlgError,
    GatewayUnreachableError,
    GraspClient,
    Readiness,
    camera_view,
)
from adavlg.v1 import grasp_pb2, grasp_pb2_grpc

VIEW = camera_view(np.ones((4, 4), np.float32), np.diag([10.0, 10.0, 1.0]), np.eye(4))


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _mock_http(client: GraspClient, handler: Callable[[httpx.Request], httpx.Response]) -> None:
    client._http.close()
    client._http = httpx.Client(base_url=client.http_url, transport=httpx.MockTransport(handler))


@pytest.fixture
def down() -> Iterator[GraspClient]:
    """A client of addresses nothing listens on."""
    port = _closed_port()
    with GraspClient(f"http://127.0.0.1:{port}", f"127.0.0.1:{port}") as c:
        yield c


@pytest.mark.parametrize("call", ["readyz", "list_hands", "grasp_types", "get_hand"])
def test_http_calls_to_a_gateway_that_is_down_name_its_url(down: GraspClient, call: str) -> None:
    # Used to be a raw httpx.ConnectError traceback ("[Errno 111] Connection refused").
    fn = getattr(down, call)
    with pytest.raises(GatewayUnreachableError, match=f"gateway HTTP {down.http_url}/.* "
                                                      "unreachable") as err:
        fn("allegro") if call == "get_hand" else fn()
    assert err.value.status == "UNAVAILABLE" and isinstance(err.value, AdavlgError)


def test_grpc_calls_to_a_gateway_that_is_down_name_its_target(down: GraspClient) -> None:
    # plan used to say "UNAVAILABLE: failed to connect to all addresses ..." without saying
    # it was the SDK that could not reach the gateway; grpc_health raised a raw RpcError.
    with pytest.raises(GatewayUnreachableError, match=f"gateway gRPC {down.grpc_target} "
                                                      "unreachable"):
        down.plan([VIEW], "allegro")
    with pytest.raises(GatewayUnreachableError, match=f"gateway gRPC {down.grpc_target}"):
        down.grpc_health()


def test_wait_ready_on_a_gateway_that_is_down_says_so(down: GraspClient) -> None:
    # Used to return Readiness(False, [], {}): "down: []" in every caller's message.
    ready = down.wait_ready(timeout_s=0.5)
    assert not ready.ready and ready.down == ["gateway"]
    assert down.http_url in ready.error


def test_http_timeout_is_a_deadline_error_naming_the_url() -> None:
    def handler(request: httpx.Request) -> httpx.Response:
        raise httpx.ReadTimeout("timed out", request=request)

    with GraspClient(timeout_s=7) as c:
        _mock_http(c, handler)
        with pytest.raises(AdavlgError, match=r"DEADLINE_EXCEEDED: GET http://127\.0\.0\.1:8080/"
                                              r"v1/hands: no answer within 7 s"):
            c.list_hands()


@pytest.mark.parametrize("response, message", [
    (httpx.Response(502, text="<html><body><h1>502 Bad Gateway</h1></body></html>",
                    headers={"content-type": "text/html"}),
     r"502: GET .*/v1/hands: non-JSON answer \(text/html\): <html><body><h1>502 Bad Gateway"),
    (httpx.Response(500, json=["boom"]), r"500: GET .*/v1/hands: \[\"boom\"\]"),
    (httpx.Response(422, json={"detail": "bad", "errors": [{"field": "views"}, "junk"]}),
     r"422: bad \[views: \]"),
    (httpx.Response(200, text="<html>not the gateway</html>",
                    headers={"content-type": "text/html"}),
     "200: GET .*/v1/hands: expected JSON from the adavlg gateway, got text/html"),
])
def test_answers_that_are_not_the_gateways_json_become_adavlg_errors(
        response: httpx.Response, message: str) -> None:
    # Used to be: AttributeError ('list' has no 'get'), KeyError 'description', or a
    # JSONDecodeError traceback for an HTML page.
    with GraspClient() as c:
        _mock_http(c, lambda request: response)
        with pytest.raises(AdavlgError, match=message):
            c.list_hands()


def test_readyz_behind_a_proxy_error_page_is_an_adavlg_error() -> None:
    # Used to be a JSONDecodeError traceback; a 503 problem document still reads as "not ready".
    with GraspClient() as c:
        _mock_http(c, lambda r: httpx.Response(502, text="Bad Gateway"))
        with pytest.raises(AdavlgError, match=r"502: GET .*/readyz: non-JSON answer"):
            c.readyz()
        _mock_http(c, lambda r: httpx.Response(503, json={
            "detail": "backends not serving: mapper", "down": ["mapper"],
            "backends": {"mapper": "NOT_SERVING"}}))
        assert c.readyz() == Readiness(False, ["mapper"], {"mapper": "NOT_SERVING"})


def test_problem_json_keeps_status_detail_request_id_and_fields() -> None:
    body = {"status": 404, "detail": "unknown hand 'nohand'", "request_id": "r1", "errors": [
        {"field": "hand", "description": "unknown"}]}
    with GraspClient() as c:
        _mock_http(c, lambda r: httpx.Response(404, json=body))
        with pytest.raises(AdavlgError) as err:
            c.get_hand("nohand")
    e = err.value
    assert (e.status, e.detail, e.request_id) == (404, "unknown hand 'nohand'", "r1")
    assert e.errors == [{"field": "hand", "description": "unknown"}]


class _Refusing(grasp_pb2_grpc.GraspServiceServicer):
    """Answers every plan as the gateway refuses one: rich status + request id trailer."""

    def PlanGrasp(self, request: grasp_pb2.PlanGraspRequest,
                  context: grpc.ServicerContext) -> grasp_pb2.PlanGraspResponse:
        detail = any_pb2.Any()
        detail.Pack(error_details_pb2.BadRequest(field_violations=[
            error_details_pb2.BadRequest.FieldViolation(field="views[0].depth",
                                                        description="required")]))
        status = status_pb2.Status(code=code_pb2.INVALID_ARGUMENT,
                                   message="views[0].depth: required", details=[detail])
        rid = dict(context.invocation_metadata()).get("x-request-id", "")
        context.set_trailing_metadata((("grpc-status-details-bin", status.SerializeToString()),
                                       ("x-request-id", rid)))
        context.abort(grpc.StatusCode.INVALID_ARGUMENT, status.message)
        raise AssertionError("unreachable")


@pytest.fixture
def refusing_gateway() -> Iterator[str]:
    server = grpc.server(futures.ThreadPoolExecutor(max_workers=2))
    grasp_pb2_grpc.add_GraspServiceServicer_to_server(_Refusing(), server)
    port = server.add_insecure_port("127.0.0.1:0")
    server.start()
    yield f"127.0.0.1:{port}"
    server.stop(None)


def test_grpc_status_with_field_violations_is_one_adavlg_error(refusing_gateway: str) -> None:
    with GraspClient(grpc_target=refusing_gateway) as c, pytest.raises(AdavlgError) as err:
        c.plan([VIEW], "allegro", request_id="rid-1")
    e = err.value
    assert not isinstance(e, GatewayUnreachableError)
    assert (e.status, e.request_id) == ("INVALID_ARGUMENT", "rid-1")
    assert e.errors == [{"field": "views[0].depth", "description": "required"}]
    # the field is said once, not as "detail [same detail]"
    assert str(e) == "INVALID_ARGUMENT: views[0].depth: required (request_id rid-1)"


class _FakeRpcError(grpc.RpcError):
    def __init__(self, code: grpc.StatusCode, details: str, trailing: tuple = ()) -> None:
        self._code, self._details, self._trailing = code, details, trailing

    def code(self) -> grpc.StatusCode:
        return self._code

    def details(self) -> str:
        return self._details

    def trailing_metadata(self) -> tuple:
        return self._trailing


class _RaisingStub:
    def __init__(self, exc: grpc.RpcError) -> None:
        self.exc = exc

    def PlanGrasp(self, *args: object, **kwargs: object) -> None:
        raise self.exc

    def Check(self, *args: object, **kwargs: object) -> None:
        raise self.exc


def test_client_side_deadline_names_the_target_and_the_timeout() -> None:
    # Used to be "DEADLINE_EXCEEDED: Deadline Exceeded": which call, which budget?
    with GraspClient(timeout_s=12) as c:
        c._grasp = _RaisingStub(_FakeRpcError(grpc.StatusCode.DEADLINE_EXCEEDED,
                                              "Deadline Exceeded"))  # type: ignore[assignment]
        with pytest.raises(AdavlgError, match=r"DEADLINE_EXCEEDED: gateway gRPC "
                                              r"127\.0\.0\.1:50050: no answer within 12 s"):
            c.plan([VIEW], "allegro")


def test_gateway_unavailable_status_is_not_mistaken_for_an_unreachable_gateway() -> None:
    # The gateway answering UNAVAILABLE (a backend down) carries its request id trailer.
    exc = _FakeRpcError(grpc.StatusCode.UNAVAILABLE, "perception unavailable",
                        (("x-request-id", "r9"),))
    with GraspClient() as c:
        c._grasp = _RaisingStub(exc)  # type: ignore[assignment]
        with pytest.raises(AdavlgError) as err:
            c.plan([VIEW], "allegro")
    assert not isinstance(err.value, GatewayUnreachableError)
    assert err.value.detail == "perception unavailable"


def test_grpc_health_of_an_unknown_service_is_an_adavlg_error() -> None:
    # Used to be a raw _InactiveRpcError with empty details.
    with GraspClient() as c:
        c._health = _RaisingStub(_FakeRpcError(grpc.StatusCode.NOT_FOUND,
                                               ""))  # type: ignore[assignment]
        with pytest.raises(AdavlgError, match=r"NOT_FOUND: gRPC health of 127\.0\.0\.1:50050: no "
                                              r"service 'nosuch'"):
            c.grpc_health("nosuch")


def test_plan_history_calls_to_a_gateway_that_is_down_name_it(down: GraspClient) -> None:
    with pytest.raises(GatewayUnreachableError, match=f"gateway gRPC {down.grpc_target}"):
        down.get_plan("abc")
    with pytest.raises(GatewayUnreachableError, match=f"gateway HTTP {down.http_url}/"):
        down.recent_plans()


@pytest.mark.parametrize("bad", ["", None, 7])
def test_plan_history_refuses_a_request_id_that_is_not_one_before_sending(
        down: GraspClient, bad: object) -> None:
    for call in (down.get_plan, down.get_plan_request):
        with pytest.raises(ValueError, match="request_id"):
            call(bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="request_id"):
        down.save_viewer(bad, "plan.html")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="top"):
        down.save_viewer("abc", "plan.html", top=0)
