"""The hand-agnostic grasp decision model D (paper §"Hand-Agnostic Grasp Evaluation").

Input: the object-centric HOI cloud |X| x (3 + 9) (coordinates; object normal, hand point,
hand normal). A light point-transformer encoder (vector self-attention over k nearest
neighbours, Point Transformer style) embeds each contact; contact-aware multi-pooling (CAMP,
eqs. base_contact_aware_pooling_weight / base_contact_descriptor) fuses max, mean and std with
softmax weights predicted from them and the contact cardinality; an MLP and a sigmoid give the
stability beta.

Weights files are ``{"format", "config", "state_dict"}`` dictionaries readable with
``torch.load(weights_only=True)``; `load_model` rebuilds the architecture from ``config`` and
refuses a file whose format or tensors do not match it.
"""

from __future__ import annotations

import os
import pickle
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

FORMAT = "adavlg.decision_model/3"  # /3: HOI in the grasp (PCF) frame
# The joint model the scorer serves unless ADAVLG_SCORER_WEIGHTS names another file.
SERVED_WEIGHTS = Path(__file__).resolve().parents[2] / "data/scorer/models/decision_model.pt"


@dataclass(frozen=True)
class ModelConfig:
    dim: int = 32
    layers: int = 1
    k: int = 8
    gravity: bool = True  # condition on world up in the grasp frame (not in the paper)
    coord_scale_per_m: float = 20.0  # contact coordinates enter the network in units of 5 cm
    head_context: bool = True  # the head also sees phi(|X|) and up_grasp (not in the paper)
    # the object cloud's centroid and extent in the grasp frame join every contact and the
    # head: where the weight acts relative to the contacts (not in the paper)
    object_context: bool = False
    # phi sees |X| before the cut to max_contacts (not in the paper): beyond 64 contacts the
    # chance that a dh3 grasp holds still rises from 62 % to over 90 % with the contact area
    uncapped_count: bool = False
    # 3 more channels per contact: where its hand point moves (m, grasp frame) as the joints
    # go from the grasp to the squeeze target -- whether the finger presses into the surface
    # or slides along it, which contacts alone do not say for multi-joint fingers
    closing: bool = False
    # The contacts the model takes per candidate, a uniform subset when there are more (the
    # HOI keeps them in a fixed random order: its first N are the cut to N). Attention costs
    # |X|^2: 32 contacts make the model about twice as fast as 64.
    max_contacts: int = 64
    # Attention keys per candidate: every contact queries its k nearest among the first N
    # (a uniform subset, like the cut above), while all max_contacts are embedded and
    # pooled. None = every contact is a key. Halves the attention's |X|^2 at 64 contacts
    # and 32 keys without thinning what the pooling sees (not in the paper).
    attention_keys: int | None = None
    # Extra logits trained on the same trial's graded outcomes (`train.OUTCOME_THRESHOLDS`:
    # stricter and looser bounds on how far the object moved, whether it came up at all).
    # They only shape what the encoder learns; beta is the first logit (not in the paper).
    outcome_heads: int = 0

    def __post_init__(self) -> None:
        if self.max_contacts < 1:
            raise ValueError(f"max_contacts must be at least 1, not {self.max_contacts}")
        if self.attention_keys is not None and self.attention_keys < 1:
            raise ValueError(f"attention_keys must be at least 1, not {self.attention_keys}")
        if self.outcome_heads < 0:
            raise ValueError(f"outcome_heads must be at least 0, not {self.outcome_heads}")


def _kth_smallest(d: torch.Tensor, k: int) -> torch.Tensor:
    """[..., 1]: the k-th smallest entry along the last axis. On a CPU numpy's introselect on
    the values is about 4x faster than an index selection (argpartition, topk) followed by a
    scatter into the mask."""
    if d.device.type == "cpu" and not d.requires_grad:
        return torch.from_numpy(np.partition(d.numpy(), k - 1, axis=-1)[..., k - 1:k])
    return d.kthvalue(k, dim=-1, keepdim=True).values


class LocalAttention(nn.Module):
    """Multi-head dot-product self-attention over each contact's k nearest contacts (masked),
    with a learned linear bias on the relative position, then a per-contact feed-forward
    layer; both residual with LayerNorm (the PTv3 block shape, on a k-NN neighbourhood).

    Contact sets are small (|X| <= 64), so the neighbourhood restriction is an attention mask
    over the dense |X| x |X| logits: the work is then a few small matrix products (one fused
    attention kernel) instead of per-neighbour gathers, which is what makes it fast on a CPU.
    """

    def __init__(self, dim: int, k: int, heads: int = 4, keys: int | None = None) -> None:
        super().__init__()
        self.k, self.heads, self.keys = k, heads, keys
        self.qkv = nn.Linear(dim, 3 * dim)
        self.pos_bias = nn.Linear(3, heads, bias=False)
        self.out = nn.Linear(dim, dim)
        self.ffn = nn.Sequential(nn.Linear(dim, 2 * dim), nn.ReLU(), nn.Linear(2 * dim, dim))
        self.norm1, self.norm2 = nn.LayerNorm(dim), nn.LayerNorm(dim)

    def forward(self, x: torch.Tensor, pos: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        B, M, C = x.shape
        N = M if self.keys is None else min(self.keys, M)  # keys per candidate
        H, k = self.heads, min(self.k, N)
        key_idx = None
        if N < M and bool((mask[:, N:].any(dim=1) & ~mask[:, :N].all(dim=1)).any()):
            # Contacts not packed first (training's dropout): the keys are the first N real
            # ones, so no real contact is left without a key.
            key_idx = torch.argsort((~mask).to(torch.int8), dim=1, stable=True)[:, :N]
        if key_idx is None:
            pos_key, mask_key = pos[:, :N], mask[:, :N]
        else:
            pos_key = pos.gather(1, key_idx[..., None].expand(-1, -1, 3))
            mask_key = mask.gather(1, key_idx)
        d = torch.cdist(pos, pos_key).masked_fill(~mask_key[:, None, :], float("inf"))
        if key_idx is None:
            # Each contact is its own nearest (0); a padding row then keeps one key: no NaN.
            d[:, :N].diagonal(dim1=1, dim2=2).zero_()
        if N < M:
            # A query that is not a key has no zero of its own; key 0 (real whenever the
            # candidate has a contact) stays finite for it, so no row is empty.
            d[..., 0].clamp_(max=1e30)
        # Additive mask over the k nearest: every contact tied with the k-th counts, so the
        # neighbourhood does not depend on the order the contacts come in. With fewer than k
        # contacts the k-th is inf; clamped, it still leaves the padding keys out.
        near = torch.where(d <= _kth_smallest(d, k).clamp_(max=1e30), 0.0, float("-inf"))
        # The bias b_h . (p_i - p_j): its p_i part is constant along each softmax row and
        # cancels, so only -b_h . p_j remains -- folded into the keys as one extra channel
        # (q gets a matching constant), which keeps one [B, 1, M, M] mask for all heads.
        # Heads are zero-padded to a multiple of 4 channels (8 + 1 -> 12): the same products,
        # and the fused CPU kernel is 20-36 % faster at 48-64 contacts.
        D = C // H
        scale = D ** -0.5
        width = D + 1 + (-(D + 1) % 4)
        proj = self.qkv(x).view(B, M, 3, H, D).permute(2, 0, 3, 1, 4)  # [3, B, H, M, D]
        q = x.new_zeros(B, H, M, width)
        q[..., :D] = proj[0]
        q[..., D] = 1.0 / scale
        kv = x.new_zeros(2, B, H, N, width)
        kv[..., :D] = proj[1:, :, :, :N] if key_idx is None else proj[1:].gather(
            3, key_idx[None, :, None, :, None].expand(2, B, H, N, D))
        kv[0, ..., D] = -self.pos_bias(pos_key).transpose(1, 2)
        att = F.scaled_dot_product_attention(q, kv[0], kv[1], attn_mask=near[:, None],
                                             scale=scale)[..., :D]  # [B, H, M, D]
        x = self.norm1(x + self.out(att.transpose(1, 2).reshape(B, M, C)))
        x = self.norm2(x + self.ffn(x))
        return x * mask[..., None]


class DecisionModel(nn.Module):
    def __init__(self, config: ModelConfig | None = None) -> None:
        super().__init__()
        self.config = config or ModelConfig()
        dim = self.config.dim
        n_in = self.n_features + (3 if self.config.gravity else 0) + (
            6 if self.config.object_context else 0)
        self.embed = nn.Sequential(nn.Linear(n_in, dim), nn.ReLU(), nn.Linear(dim, dim))
        self.blocks = nn.ModuleList(LocalAttention(dim, self.config.k,
                                                   keys=self.config.attention_keys)
                                    for _ in range(self.config.layers))
        self.phi = nn.Sequential(nn.Linear(1, 16), nn.ReLU(), nn.Linear(16, 16))
        self.psi = nn.Sequential(nn.Linear(3 * dim + 16, dim), nn.ReLU(), nn.Linear(dim, 3))
        head_in = dim + (16 + 3 if self.config.head_context else 0) + (
            6 if self.config.object_context else 0)
        self.head = nn.Sequential(nn.Linear(head_in, dim), nn.ReLU(),
                                  nn.Linear(dim, 1 + self.config.outcome_heads))

    @property
    def n_features(self) -> int:
        """Channels per contact the model takes: 12, plus 3 with ``config.closing``."""
        return 12 + (3 if self.config.closing else 0)

    def forward(self, features: torch.Tensor, mask: torch.Tensor,
                up_grasp: torch.Tensor | None = None,
                object_grasp: torch.Tensor | None = None,
                contact_count: torch.Tensor | None = None,
                outcomes: bool = False) -> torch.Tensor:
        """features [B, M, 12] (xyz first, grasp frame), mask [B, M], up_grasp [B, 3] (world +z
        in the grasp frame; required when config.gravity), object_grasp [B, 6] (centroid and
        extent, m, grasp frame; required when config.object_context), contact_count [B] (|X|
        before the cut to M; required when config.uncapped_count) -> logits [B]
        (beta = sigmoid); with ``outcomes``, [B, 1 + config.outcome_heads]: beta's logit
        first, then the graded outcomes'."""
        # Coordinates are a few cm while normals are unit: bring both to O(1) before any layer
        # (as a scale on the first layer's weights, which is the same product).
        scale = torch.ones(features.shape[-1], dtype=features.dtype, device=features.device)
        scale[0:3] = scale[6:9] = self.config.coord_scale_per_m
        if features.shape[-1] != self.n_features:
            raise ValueError(f"features have {features.shape[-1]} channels per contact, this "
                             f"model takes {self.n_features}")
        scale[12:15] = self.config.coord_scale_per_m  # closing displacement (m), if any
        pos = features[..., :3] * self.config.coord_scale_per_m
        # What is the same for every contact of a candidate (world up, where the object sits)
        # enters the first layer once per candidate instead of being copied to each contact.
        context = []
        if self.config.gravity:
            if up_grasp is None:
                raise ValueError("this decision model needs up_grasp (config.gravity)")
            context.append(up_grasp)
        obj = None
        if self.config.object_context:
            if object_grasp is None:
                raise ValueError("this decision model needs object_grasp (config.object_context)")
            obj = object_grasp * self.config.coord_scale_per_m
            context.append(obj)
        first = self.embed[0]
        n_f = self.n_features
        h = F.linear(features, first.weight[:, :n_f] * scale)
        if context:
            h = h + F.linear(torch.cat(context, dim=1), first.weight[:, n_f:],
                             first.bias)[:, None]
        else:
            h = h + first.bias
        x = self.embed[2](self.embed[1](h)) * mask[..., None]
        for block in self.blocks:
            x = block(x, pos, mask)
        m = mask[..., None].float()
        n = m.sum(dim=1).clamp(min=1.0)
        u_mean = (x * m).sum(dim=1) / n
        u_max = x.masked_fill(~mask[..., None], -1e9).amax(dim=1)
        u_max = torch.where(mask.any(dim=1, keepdim=True), u_max, torch.zeros_like(u_max))
        u_std = (((x - u_mean[:, None]) ** 2 * m).sum(dim=1) / n).clamp(min=1e-8).sqrt()
        if self.config.uncapped_count:
            if contact_count is None:
                raise ValueError("this decision model needs contact_count (config.uncapped_count)")
            count = contact_count.to(x.dtype)[:, None]
        else:
            count = mask.sum(dim=1, keepdim=True).to(x.dtype)
        card = self.phi(torch.log1p(count))
        w = F.softmax(self.psi(torch.cat([u_max, u_mean, u_std, card], dim=1)), dim=1)
        z = w[:, :1] * u_max + w[:, 1:2] * u_mean + w[:, 2:3] * u_std
        if self.config.head_context:
            # CAMP only lets |X| re-weight the pooled vectors; the contact count itself, and
            # which way gravity pulls, predict stability directly.
            up = up_grasp if up_grasp is not None else torch.zeros_like(z[:, :3])
            z = torch.cat([z, card, up], dim=1)
        if obj is not None:
            z = torch.cat([z, obj], dim=1)
        logits = self.head(z) if outcomes else self.head(z)[:, 0]
        # An empty HOI is no evidence that the hand touches the object at all: beta ~ 0. Left
        # to the head, a model with object context extrapolates from the centroid alone and
        # may call a hand 36 cm away stable. On validation this costs allegro / inspire
        # 1.1 / 1.6 points: some grasps hold on sides no camera saw (2 % of the trials).
        touches = mask.any(dim=1)
        return torch.where(touches[:, None] if outcomes else touches, logits,
                           torch.full_like(logits, EMPTY_HOI_LOGIT))


EMPTY_HOI_LOGIT = -20.0  # beta = 2e-9


class WeightsError(ValueError):
    """A weights file that is not a decision model of this architecture."""


def save_model(model: DecisionModel, path: Path) -> None:
    """Atomically: a kill mid-write leaves the file that was there (the served weights)."""
    tmp = path.with_name(path.name + ".tmp")
    torch.save({"format": FORMAT, "config": asdict(model.config),
                "state_dict": model.state_dict()}, tmp)
    os.replace(tmp, path)


def load_model(path: Path) -> DecisionModel:
    """The model in ``path``, loaded with ``weights_only=True`` (no code from the file)."""
    try:
        blob = torch.load(path, weights_only=True, map_location="cpu")
    except (pickle.UnpicklingError, RuntimeError, EOFError, ValueError) as exc:
        # weights_only refuses anything but plain tensors and containers; a file that is not
        # a torch archive at all fails in the unzip.
        raise WeightsError(f"{path}: not a torch weights file of plain tensors") from exc
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        found = blob.get("format") if isinstance(blob, dict) else type(blob).__name__
        raise WeightsError(f"{path}: not a {FORMAT} weights file (format {found!r})")
    try:
        model = DecisionModel(ModelConfig(**blob["config"]))
        model.load_state_dict(blob["state_dict"], strict=True)
    except (TypeError, KeyError, RuntimeError, ValueError) as exc:
        raise WeightsError(f"{path}: tensors do not match the decision-model architecture "
                           f"{blob.get('config')}: {str(exc).splitlines()[0]}") from exc
    return model.eval()
