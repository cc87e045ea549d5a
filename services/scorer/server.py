"""ScorerService servicer: HOI of every candidate -> decision model -> stability beta."""

from __future__ import annotations

import asyncio
import json
import os
from collections.abc import Sequence
from pathlib import Path

import grpc
import numpy as np

from adavlg.codecs import InvalidArgumentError, from_ndarray, is_set, poses_to_matrices, to_ndarray
from adavlg.v1 import scorer_pb2 as pb
from adavlg.v1 import scorer_pb2_grpc as pb_grpc
from adavlg.v1 import types_pb2 as types_pb
from services.runtime.config import env_int, env_str
from services.runtime.errors import NotFoundError, UnimplementedError
from services.runtime.interceptors import current_request_id
from services.runtime.logs import get_logger
from services.runtime.server import ServiceDefinition


def outward_normals(points_m: np.ndarray) -> np.ndarray:
    """PCA normals for a client that sent points only, flipped away from the cloud centroid
    (right for the convex-ish objects a grasp interface describes)."""
    from services.perception.fusion import estimate_normals

    pts = np.asarray(points_m, np.float64)
    n = estimate_normals(pts)
    flip = np.einsum("ij,ij->i", n, pts - pts.mean(axis=0)) < 0
    n[flip] *= -1
    return n


def candidate_joints(hand_name: str, joint_names: Sequence[str],
                     candidates: Sequence[types_pb.HandGrasp], preshape: bool,
                     model_version: str = "",
                     ) -> tuple[np.ndarray, np.ndarray | None]:
    """q_full [K, n] in the hand's joint order (joints a candidate leaves out stay 0) and, with
    ``preshape``, the preshape it closes from, each candidate naming its own joint order;
    decoded with numpy per distinct name list (a request has a few), not per candidate."""
    index = {n: i for i, n in enumerate(joint_names)}
    K, n = len(candidates), len(joint_names)
    names = [tuple(g.joint_names) for g in candidates]
    n_names = np.array([len(t) for t in names], np.int64)
    fields = [("joint_positions", "must match joint_names")]
    if preshape:
        fields.append(("preshape_joint_positions",
                       f"this scorer model ({model_version}) needs the open preshape the hand "
                       "closes from, one value per joint name"))
    values = []
    for attr, problem in fields:
        count = np.array([len(getattr(g, attr)) for g in candidates], np.int64)
        wrong = np.flatnonzero(count != n_names)
        if len(wrong):
            raise InvalidArgumentError.single(f"candidates[{wrong[0]}].{attr}", problem)
        flat = np.fromiter((v for g in candidates for v in getattr(g, attr)), np.float64,
                           int(count.sum()))
        start = np.concatenate([[0], np.cumsum(count)[:-1]]).astype(np.int64)
        bad = np.flatnonzero(~np.isfinite(flat))
        if len(bad):  # NaN joints would give NaN hand points: a silent, meaningless beta
            k = int(np.searchsorted(start, bad[0], side="right") - 1)
            raise InvalidArgumentError.single(f"candidates[{k}].{attr}",
                                              "non-finite joint position (rad or m)")
        values.append((flat, start))
    out = [np.zeros((K, n)) for _ in values]
    groups: dict[tuple[str, ...], list[int]] = {}
    for k, t in enumerate(names):
        groups.setdefault(t, []).append(k)
    for t, ks in groups.items():
        unknown = [name for name in t if name not in index]
        if unknown:
            raise InvalidArgumentError.single(f"candidates[{ks[0]}].joint_names",
                                              f"'{unknown[0]}' is not a joint of {hand_name}")
        if len(set(t)) < len(t):
            twice = next(name for name in t if t.count(name) > 1)
            raise InvalidArgumentError.single(f"candidates[{ks[0]}].joint_names",
                                              f"'{twice}' is named more than once")
        cols = np.array([index[name] for name in t], np.int64)
        rows = np.asarray(ks)
        for (flat, start), q in zip(values, out, strict=True):
            q[rows[:, None], cols] = flat[start[rows][:, None] + np.arange(len(t))]
    return out[0], (out[1] if preshape else None)


_FLOATS = ("float32", "float64")
_log = get_logger("adavlg.scorer")


class ScorerServicer(pb_grpc.ScorerServiceServicer):
    def __init__(self) -> None:
        self.model = None
        self.model_version = ""
        self.threads = 1
        self.parts = None  # PartScheduler, made with the model
        # The committed joint model by default; ADAVLG_SCORER_WEIGHTS=none serves no model
        # (Score then answers UNIMPLEMENTED and the gateway ranks without it).
        from services.scorer.model import SERVED_WEIGHTS

        path = env_str("ADAVLG_SCORER_WEIGHTS", str(SERVED_WEIGHTS))
        self.weights = None if path.lower() in ("", "none") else Path(path)

    async def load(self) -> None:
        if self.weights is None:
            return  # no model configured: Score answers UNIMPLEMENTED, saying so
        if not self.weights.is_file():
            raise FileNotFoundError(f"ADAVLG_SCORER_WEIGHTS={self.weights} does not exist")
        import torch

        from services.scorer.model import load_model
        from services.scorer.scoring import PartScheduler

        self.threads = env_int("ADAVLG_TORCH_THREADS", 1)
        torch.set_num_threads(self.threads)
        self.model = load_model(self.weights)
        # a lone request is split over the cores its neighbours leave idle (scoring.py)
        workers = env_int("ADAVLG_SCORER_WORKERS", len(os.sched_getaffinity(0)))
        if workers < 1:
            raise ValueError(f"ADAVLG_SCORER_WORKERS={workers}: must be at least 1 (1 scores "
                             "every request whole)")
        self.parts = PartScheduler(workers)
        card = self.weights.with_suffix(".json")
        meta = json.loads(card.read_text()) if card.is_file() else {}
        self.model_version = f"{self.weights.name}@{meta.get('commit', 'unknown')[:12]}"
        await asyncio.to_thread(self._warm_up)

    def _warm_up(self) -> None:
        """Score one grasp per hand on a tiny cloud, so the first real request of each hand
        does not pay for imports, the hand's tables and surface patches, or torch's first
        call (the demo's first requests took 0.4-1.3 s in the scorer without this)."""
        from services.hands.registry import list_hands, load_hand
        from services.scorer.hoi import grasp_frames
        from services.scorer.scoring import score_candidates

        cloud = np.random.default_rng(0).normal(scale=0.03, size=(256, 3))
        normals = cloud / np.linalg.norm(cloud, axis=1, keepdims=True)
        for name in list_hands():
            try:
                hand = load_hand(name)
                frames = grasp_frames(hand, hand.grasp_type_names[:1], np.array([0.05]))
                q = np.zeros((1, len(hand.joint_names)))
                score_candidates(self.model, hand, np.eye(4)[None], q, frames, cloud, normals,
                                 q_closing=q if self.model.config.closing else None)
            except Exception as exc:  # a broken user hand must not keep the service down
                _log.warning("scorer warm-up failed", hand=name, error=str(exc))

    def _score(self, request: pb.ScoreRequest) -> pb.ScoreResponse:
        from services.hands.registry import list_hands, load_hand
        from services.scorer.hoi import grasp_frames, squeeze_target
        from services.scorer.scoring import score_candidates

        if not request.hand:
            raise InvalidArgumentError.single(
                "hand", f"required: the hand the candidates are for; known: "
                f"{', '.join(list_hands())}")
        try:
            hand = load_hand(request.hand)
        except KeyError as exc:
            raise NotFoundError(f"unknown hand '{request.hand}'; known: "
                                f"{', '.join(list_hands())}") from exc
        pts = from_ndarray(request.object.points_m, "object.points_m", dtypes=_FLOATS,
                           shape=(None, 3), allow_empty=False)
        if is_set(request.object.normals):
            nrm = from_ndarray(request.object.normals, "object.normals", dtypes=_FLOATS,
                               shape=(len(pts), 3)).astype(np.float64)
            # Only the direction means anything; a zero vector has none.
            length = np.linalg.norm(nrm, axis=1)
            zero = np.flatnonzero(length < 1e-6)
            if len(zero):
                raise InvalidArgumentError.single(
                    "object.normals", f"row {zero[0]} has zero length; send unit normals, or "
                    "none and the scorer estimates them")
            nrm = nrm / length[:, None]
        elif len(pts) < 3:
            raise InvalidArgumentError.single(
                "object.normals", f"required with fewer than 3 points (got {len(pts)}): "
                "normals cannot be estimated from them")
        else:
            nrm = outward_normals(pts)
        # A candidate may leave its hand unset; one naming another hand is not this request's.
        other = [k for k, g in enumerate(request.candidates) if g.hand and g.hand != hand.name]
        if other:
            raise InvalidArgumentError.single(
                f"candidates[{other[0]}].hand",
                f"'{request.candidates[other[0]].hand}' is not the request's hand "
                f"'{hand.name}': score each hand's candidates in its own request")
        closing = self.model.config.closing
        T = poses_to_matrices([g.base_pose for g in request.candidates],
                              "candidates[{}].base_pose")
        q, q_pre = candidate_joints(hand.name, hand.joint_names, request.candidates, closing,
                                    self.model_version)
        width_m = np.array([g.width_m for g in request.candidates], np.float64)
        bad = np.flatnonzero(~np.isfinite(width_m) | (width_m < 0))
        if len(bad):
            raise InvalidArgumentError.single(f"candidates[{bad[0]}].width_m",
                                              "must be a finite opening width >= 0 (m)")
        try:
            frames = grasp_frames(hand, [g.grasp_type for g in request.candidates], width_m)
        except KeyError as exc:
            k = [g.grasp_type for g in request.candidates].index(exc.args[0])
            problem = (f"'{exc.args[0]}' is not a grasp type of {hand.name}" if exc.args[0]
                       else "required: the HOI is expressed in the grasp type's contact frame")
            raise InvalidArgumentError.single(
                f"candidates[{k}].grasp_type",
                f"{problem}; known: {', '.join(hand.grasp_type_names)}") from exc
        with self.parts.request() as parts:
            beta, counts = score_candidates(
                self.model, hand, T, q, frames, pts, nrm,
                q_closing=None if q_pre is None else squeeze_target(q, q_pre),
                workers=self.threads, parts=parts, scheduler=self.parts)
        return pb.ScoreResponse(request_id=current_request_id(),
                                stability=to_ndarray(beta.astype(np.float32)),
                                contact_counts=to_ndarray(counts.astype(np.int32)),
                                model_version=self.model_version)

    async def Score(self, request: pb.ScoreRequest,
                    context: grpc.aio.ServicerContext) -> pb.ScoreResponse:
        if self.model is None:
            raise UnimplementedError(
                "Score is not available: this scorer was started with "
                "ADAVLG_SCORER_WEIGHTS=none (set it to weights from `adavlg scorer train`, or "
                "unset it for the committed model). Candidates are ranked without it.")
        return await asyncio.to_thread(self._score, request)


def definition() -> ServiceDefinition:
    servicer = ScorerServicer()
    return ServiceDefinition("scorer", servicer, pb_grpc.add_ScorerServiceServicer_to_server,
                             load=servicer.load)
