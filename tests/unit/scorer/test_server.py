"""ScorerService: serves the committed model by default; with ADAVLG_SCORER_WEIGHTS=none it
says why it cannot score."""

from __future__ import annotations

import asyncio
from pathlib import Path

import numpy as np
import pytest

from adavlg.codecs import InvalidArgumentError, from_ndarray, matrix_to_pose, to_ndarray
from adavlg.v1 import scorer_pb2, types_pb2
from services.hands.registry import load_hand
from services.mapper.core import CGRs, MapperOptions, map_grasps
from services.runtime.errors import UnimplementedError
from services.scorer.server import ScorerServicer
from tests.boxes import box_surface
from tests.helpers import ROOT

WEIGHTS = ROOT / "data" / "scorer" / "models" / "decision_model.pt"


def _request() -> scorer_pb2.ScoreRequest:
    hand = load_hand("parallel")
    pts, nrm = box_surface(np.array([0.04, 0.06, 0.08]), spacing_m=0.003)
    cgr = CGRs(np.array([[-0.02, 0.0, 0.06]]), np.array([[0.0, 0.0, -1.0]]),
               np.array([[1.0, 0.0, 0.0]]), np.array([0.04]), np.array([1.0]))
    m = map_grasps(cgr, hand, options=MapperOptions(depths_m=np.array([0.0, 0.02])))
    req = scorer_pb2.ScoreRequest(hand="parallel")
    req.object.points_m.CopyFrom(to_ndarray(pts.astype(np.float32)))
    req.object.normals.CopyFrom(to_ndarray(nrm.astype(np.float32)))
    for T, q, t in zip(m.T_world_base, m.q_full, m.grasp_type_index, strict=True):
        req.candidates.append(types_pb2.HandGrasp(
            hand="parallel", grasp_type=m.grasp_type_names[t], width_m=0.04,
            base_pose=matrix_to_pose(T), joint_names=hand.joint_names,
            joint_positions=q.tolist()))
    return req


def test_scores_candidates_with_the_committed_model(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("ADAVLG_SCORER_WEIGHTS", raising=False)
    servicer = ScorerServicer()
    asyncio.run(servicer.load())
    resp = servicer._score(_request())
    beta = from_ndarray(resp.stability, "stability")
    counts = from_ndarray(resp.contact_counts, "contact_counts")
    assert beta.shape == (2,) and ((beta >= 0) & (beta <= 1)).all()
    assert (counts > 0).all() and resp.model_version.startswith(Path(WEIGHTS).name)
    # Points without normals: the scorer estimates outward normals, scores much the same.
    bare = _request()
    bare.object.ClearField("normals")
    beta_bare = from_ndarray(servicer._score(bare).stability, "stability")
    assert np.abs(beta_bare - beta).max() < 0.2
    # Normals of any length mean their direction; a zero one is refused.
    scaled = _request()
    n = from_ndarray(scaled.object.normals, "normals") * 3.0
    scaled.object.normals.CopyFrom(to_ndarray(n))
    np.testing.assert_allclose(from_ndarray(servicer._score(scaled).stability, "stability"),
                               beta, atol=1e-5)
    n[5] = 0.0
    scaled.object.normals.CopyFrom(to_ndarray(n))
    with pytest.raises(InvalidArgumentError, match="row 5") as err:
        servicer._score(scaled)
    assert err.value.violations[0].field == "object.normals"
    bad = _request()
    bad.candidates[0].joint_names[0] = "elbow"
    with pytest.raises(InvalidArgumentError, match="elbow"):
        servicer._score(bad)
    # What would make garbage HOI (NaN joints or width, a joint named twice) is refused,
    # naming the candidate's field, rather than scored or crashing.
    for field, spoil in (("joint_positions", lambda g: g.joint_positions.__setitem__(0, np.nan)),
                         ("width_m", lambda g: setattr(g, "width_m", np.inf)),
                         ("width_m", lambda g: setattr(g, "width_m", -0.01)),
                         ("joint_names", lambda g: g.joint_names.__setitem__(
                             1, g.joint_names[0]))):
        bad = _request()
        spoil(bad.candidates[1])
        with pytest.raises(InvalidArgumentError) as err:
            servicer._score(bad)
        assert err.value.violations[0].field == f"candidates[1].{field}"
    # The grasp type names the frame the contacts are expressed in: required, and checked.
    for grasp_type, message in (("Tripod", "not a grasp type of parallel"), ("", "required")):
        bad = _request()
        bad.candidates[1].grasp_type = grasp_type
        with pytest.raises(InvalidArgumentError, match=message) as err:
            servicer._score(bad)
        assert err.value.violations[0].field == "candidates[1].grasp_type"


def test_a_request_that_cannot_be_scored_as_sent_is_refused_naming_the_field(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """No hand, a candidate of another hand, or too few points to estimate normals from:
    each is refused naming its field, not scored as something else or crashed on."""
    monkeypatch.delenv("ADAVLG_SCORER_WEIGHTS", raising=False)
    servicer = ScorerServicer()
    asyncio.run(servicer.load())

    def no_hand(r: scorer_pb2.ScoreRequest) -> None:
        r.hand = ""

    def other_hand(r: scorer_pb2.ScoreRequest) -> None:
        r.candidates[1].hand = "dh3"  # its joints are the parallel's: it would score

    def one_point(r: scorer_pb2.ScoreRequest) -> None:
        r.object.points_m.CopyFrom(to_ndarray(np.array([[0.0, 0.0, 0.05]], np.float32)))
        r.object.ClearField("normals")

    for spoil, field, message in ((no_hand, "hand", "required"),
                                  (other_hand, "candidates[1].hand", "not the request's"),
                                  (one_point, "object.normals", "fewer than 3 points")):
        bad = _request()
        spoil(bad)
        with pytest.raises(InvalidArgumentError, match=message) as err:
            servicer._score(bad)
        assert err.value.violations[0].field == field
    # A candidate that leaves its hand unset is the request's, and one point with its
    # normal is enough to score against.
    req = _request()
    req.candidates[0].hand = ""
    req.object.points_m.CopyFrom(to_ndarray(np.array([[0.0, 0.0, 0.05]], np.float32)))
    req.object.normals.CopyFrom(to_ndarray(np.array([[0.0, 0.0, 1.0]], np.float32)))
    beta = from_ndarray(servicer._score(req).stability, "stability")
    assert beta.shape == (2,) and np.isfinite(beta).all()


def test_without_weights_score_is_unimplemented(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ADAVLG_SCORER_WEIGHTS", "none")
    servicer = ScorerServicer()
    asyncio.run(servicer.load())
    with pytest.raises(UnimplementedError, match="ADAVLG_SCORER_WEIGHTS"):
        asyncio.run(servicer.Score(_request(), None))  # type: ignore[arg-type]


def test_a_closing_model_needs_and_uses_the_preshape(monkeypatch: pytest.MonkeyPatch,
                                                     tmp_path: Path) -> None:
    """A model with closing channels is served from the weights file alone: it scores
    candidates that carry their preshape, its beta depends on that preshape, and a candidate
    without one is refused naming the field."""
    import torch

    from services.scorer.model import DecisionModel, ModelConfig, save_model

    torch.manual_seed(0)
    path = tmp_path / "closing.pt"
    save_model(DecisionModel(ModelConfig(object_context=True, closing=True)), path)
    monkeypatch.setenv("ADAVLG_SCORER_WEIGHTS", str(path))
    servicer = ScorerServicer()
    asyncio.run(servicer.load())
    req = _request()
    with pytest.raises(InvalidArgumentError, match="preshape") as err:
        servicer._score(req)
    assert err.value.violations[0].field == "candidates[0].preshape_joint_positions"
    betas = []
    for opening_m in (0.005, 0.03):  # jaws that open 5 mm or 30 mm wider than the grasp
        for g in req.candidates:
            g.preshape_joint_positions[:] = [q + opening_m for q in g.joint_positions]
        betas.append(from_ndarray(servicer._score(req).stability, "stability"))
    assert all(((b >= 0) & (b <= 1)).all() for b in betas)
    assert np.abs(betas[0] - betas[1]).max() > 1e-4


def test_candidates_decode_in_any_joint_order_and_a_short_one_is_named() -> None:
    from services.scorer.server import candidate_joints

    hand = load_hand("allegro")
    rng = np.random.default_rng(0)
    q = rng.uniform(0.0, 1.0, (6, len(hand.joint_names)))
    cands = []
    for k, qk in enumerate(q):
        order = rng.permutation(len(qk)) if k % 2 else np.arange(len(qk))
        cands.append(types_pb2.HandGrasp(
            joint_names=[hand.joint_names[i] for i in order], joint_positions=qk[order],
            preshape_joint_positions=qk[order] - 0.1))
    q_full, q_pre = candidate_joints("allegro", hand.joint_names, cands, preshape=True)
    np.testing.assert_array_equal(q_full, q)
    np.testing.assert_allclose(q_pre, q - 0.1)
    # A candidate naming only some joints: the rest stay 0.
    cands[2] = types_pb2.HandGrasp(joint_names=hand.joint_names[:3], joint_positions=[1, 2, 3])
    q_full, q_pre = candidate_joints("allegro", hand.joint_names, cands, preshape=False)
    assert q_pre is None and q_full[2, :3].tolist() == [1, 2, 3] and not q_full[2, 3:].any()
    del cands[4].joint_positions[-1]
    with pytest.raises(InvalidArgumentError) as err:
        candidate_joints("allegro", hand.joint_names, cands, preshape=False)
    assert err.value.violations[0].field == "candidates[4].joint_positions"
    with pytest.raises(InvalidArgumentError) as err:
        candidate_joints("allegro", hand.joint_names, cands[:3], preshape=True)
    assert err.value.violations[0].field == "candidates[2].preshape_joint_positions"


def test_the_part_pool_follows_its_setting_and_refuses_zero(monkeypatch: pytest.MonkeyPatch,
                                                           ) -> None:
    monkeypatch.delenv("ADAVLG_SCORER_WEIGHTS", raising=False)
    monkeypatch.setenv("ADAVLG_SCORER_WORKERS", "3")
    servicer = ScorerServicer()
    asyncio.run(servicer.load())
    assert servicer.parts.workers == 3
    servicer.parts.shutdown()
    monkeypatch.setenv("ADAVLG_SCORER_WORKERS", "0")
    with pytest.raises(ValueError, match="ADAVLG_SCORER_WORKERS=0"):
        asyncio.run(ScorerServicer().load())
