"""The scorer on its own through the SDK (`adavlg.scorer.ScorerClient`): a robot scores grasps
of its own planner over gRPC against a real ScorerService process."""

from __future__ import annotations

import signal

import numpy as np
import pytest
from grpc_health.v1 import health_pb2

from adavlg.client import AdavlgError, GatewayUnreachableError
from adavlg.codecs import InvalidArgumentError
from adavlg.scorer import ScorerClient, hand_grasp
from services.hands.registry import load_hand
from services.mapper.core import CGRs, MapperOptions, map_grasps
from tests.boxes import box_surface
from tests.helpers import free_ports, spawn, stack_env, wait_until


@pytest.fixture(scope="module")
def scorer_target(tmp_path_factory: pytest.TempPathFactory):
    import grpc
    from grpc_health.v1 import health_pb2_grpc

    log_dir = tmp_path_factory.mktemp("scorer")
    env = stack_env(log_dir)
    proc = spawn(["-m", "services.scorer"], env, log_dir / "scorer.log")
    target = env["ADAVLG_SCORER_ADDR"]

    def serving() -> bool:
        try:
            with grpc.insecure_channel(target) as ch:
                status = health_pb2_grpc.HealthStub(ch).Check(
                    health_pb2.HealthCheckRequest(service=""), timeout=1.0).status
            return status == health_pb2.HealthCheckResponse.SERVING
        except grpc.RpcError:
            return False

    try:
        assert wait_until(serving, 120), (log_dir / "scorer.log").read_text()[-2000:]
        yield target
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)


def _box_grasps() -> tuple[np.ndarray, np.ndarray, list]:
    """The parallel jaw's mapped grasps across a 4 cm box, as a robot's planner would give."""
    hand = load_hand("parallel")
    pts, nrm = box_surface(np.array([0.04, 0.06, 0.08]), spacing_m=0.003)
    cgr = CGRs(np.array([[-0.02, 0.0, 0.06]]), np.array([[0.0, 0.0, -1.0]]),
               np.array([[1.0, 0.0, 0.0]]), np.array([0.04]), np.array([1.0]))
    m = map_grasps(cgr, hand, options=MapperOptions(depths_m=np.array([0.0, 0.02])))
    grasps = [hand_grasp("parallel", m.grasp_type_names[t], T, hand.joint_names, q, width_m=0.04)
              for T, q, t in zip(m.T_world_base, m.q_full, m.grasp_type_index, strict=True)]
    return pts.astype(np.float32), nrm.astype(np.float32), grasps


def test_a_robot_scores_its_own_grasps_and_a_hand_far_away_scores_low(scorer_target: str) -> None:
    pts, nrm, grasps = _box_grasps()
    far = hand_grasp("parallel", grasps[0].grasp_type,
                     np.array([[1, 0, 0, 0.5], [0, 1, 0, 0.5], [0, 0, 1, 0.5], [0, 0, 0, 1.0]]),
                     list(grasps[0].joint_names), list(grasps[0].joint_positions), width_m=0.04)
    with ScorerClient(scorer_target) as scorer:
        assert scorer.health() == "SERVING"
        result = scorer.score("parallel", pts, [*grasps, far], object_normals=nrm,
                              request_id="sdk-1")
    assert len(result) == len(grasps) + 1 and result.request_id == "sdk-1"
    assert result.stability.dtype == np.float32 and result.contact_counts.dtype == np.int32
    assert (result.contact_counts[:-1] > 0).all() and result.contact_counts[-1] == 0
    assert result.stability[-1] < 0.1 < result.stability[:-1].max()
    assert result.model_version.startswith("decision_model.pt")


def test_refusals_name_the_field_and_a_missing_scorer_names_its_address(
        scorer_target: str) -> None:
    pts, _, grasps = _box_grasps()
    wrong = hand_grasp("parallel", grasps[0].grasp_type, np.eye(4), ["elbow"], [0.1], 0.04)
    with ScorerClient(scorer_target) as scorer, pytest.raises(AdavlgError) as err:
        scorer.score("parallel", pts, [grasps[0], wrong])
    assert err.value.status == "INVALID_ARGUMENT"
    assert err.value.errors[0]["field"].startswith("candidates[1].joint_names")
    with pytest.raises(InvalidArgumentError, match="T_world_base"):
        hand_grasp("parallel", "Prismatic_2_Finger", np.eye(4) * 2, ["a"], [0.0], 0.04)
    with pytest.raises(InvalidArgumentError, match="joint_positions"):
        hand_grasp("parallel", "Prismatic_2_Finger", np.eye(4), ["a", "b"], [0.0], 0.04)
    (port,) = free_ports(1)
    with ScorerClient(f"127.0.0.1:{port}", timeout_s=5) as scorer, \
            pytest.raises(GatewayUnreachableError, match=f"scorer gRPC 127.0.0.1:{port}"):
        scorer.score("parallel", pts, grasps)
