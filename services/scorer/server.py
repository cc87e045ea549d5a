"""ScorerService servicer: HOI of every candidate -> decision model -> stability beta."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

import grpc
import numpy as np

from adavlg.codecs import InvalidArgumentError, from_ndarray, is_set, pose_to_matrix, to_ndarray
from adavlg.v1 import scorer_pb2 as pb
from adavlg.v1 import scorer_pb2_grpc as pb_grpc
from services.runtime.config import env_int, env_str
from services.runtime.errors import NotFoundError, UnimplementedError
from services.runtime.interceptors import current_request_id
from services.runtime.server import ServiceDefinition

# No model is served by default yet: the first one (data/scorer/models/decision_model_v0.pt)
# ranks no better than the type prior in clutter and its HOI costs ~2.7 s per 512
# candidates. Point ADAVLG_SCORER_WEIGHTS at a weights file to serve one.
_FLOATS = ("float32", "float64")


class ScorerServicer(pb_grpc.ScorerServiceServicer):
    def __init__(self) -> None:
        self.model = None
        self.model_version = ""
        path = env_str("ADAVLG_SCORER_WEIGHTS", "")
        self.weights = Path(path) if path else None

    async def load(self) -> None:
        if self.weights is None:
            return  # no model configured: Score answers UNIMPLEMENTED, saying so
        if not self.weights.is_file():
            raise FileNotFoundError(f"ADAVLG_SCORER_WEIGHTS={self.weights} does not exist")
        import torch

        from services.scorer.model import DecisionModel

        torch.set_num_threads(env_int("ADAVLG_TORCH_THREADS", 1))
        model = DecisionModel()
        model.load_state_dict(torch.load(self.weights, weights_only=True))
        model.eval()
        self.model = model
        card = self.weights.with_suffix(".json")
        meta = json.loads(card.read_text()) if card.is_file() else {}
        self.model_version = f"{self.weights.name}@{meta.get('commit', 'unknown')[:12]}"

    def _score(self, request: pb.ScoreRequest) -> pb.ScoreResponse:
        from services.hands.registry import list_hands, load_hand
        from services.scorer.hoi import extract_hoi
        from services.scorer.train import predict

        try:
            hand = load_hand(request.hand)
        except KeyError as exc:
            raise NotFoundError(f"unknown hand '{request.hand}'; known: "
                                f"{', '.join(list_hands())}") from exc
        pts = from_ndarray(request.object.points_m, "object.points_m", dtypes=_FLOATS,
                           shape=(None, 3), allow_empty=False)
        if not is_set(request.object.normals):
            raise InvalidArgumentError.single("object.normals", "required to score contacts")
        nrm = from_ndarray(request.object.normals, "object.normals", dtypes=_FLOATS,
                           shape=(len(pts), 3))
        index = {n: i for i, n in enumerate(hand.joint_names)}
        K = len(request.candidates)
        T = np.zeros((K, 4, 4))
        q = np.zeros((K, len(hand.joint_names)))
        for k, g in enumerate(request.candidates):
            T[k] = pose_to_matrix(g.base_pose, f"candidates[{k}].base_pose")
            if len(g.joint_names) != len(g.joint_positions):
                raise InvalidArgumentError.single(f"candidates[{k}].joint_positions",
                                                  "must match joint_names")
            for name, v in zip(g.joint_names, g.joint_positions, strict=True):
                if name not in index:
                    raise InvalidArgumentError.single(f"candidates[{k}].joint_names",
                                                      f"'{name}' is not a joint of {hand.name}")
                q[k, index[name]] = v
        hoi = extract_hoi(hand, T, q, pts, nrm)
        beta = predict(self.model, hoi.features, hoi.mask) if K else np.zeros(0, np.float32)
        return pb.ScoreResponse(request_id=current_request_id(),
                                stability=to_ndarray(beta.astype(np.float32)),
                                contact_counts=to_ndarray(hoi.counts.astype(np.int32)),
                                model_version=self.model_version)

    async def Score(self, request: pb.ScoreRequest,
                    context: grpc.aio.ServicerContext) -> pb.ScoreResponse:
        if self.model is None:
            raise UnimplementedError(
                "Score is not available: no decision model is served (set "
                "ADAVLG_SCORER_WEIGHTS to weights from `adavlg scorer train`; the learned "
                "scorer lands with issue 5). Candidates are ranked without it.")
        return await asyncio.to_thread(self._score, request)


def definition() -> ServiceDefinition:
    servicer = ScorerServicer()
    return ServiceDefinition("scorer", servicer, pb_grpc.add_ScorerServiceServicer_to_server,
                             load=servicer.load)
