"""The hand-agnostic grasp decision model D (paper §"Hand-Agnostic Grasp Evaluation").

Input: the object-centric HOI cloud |X| x (3 + 9) (coordinates; object normal, hand point,
hand normal). A light point-transformer encoder (vector self-attention over k nearest
neighbours, Point Transformer style) embeds each contact; contact-aware multi-pooling (CAMP,
eqs. base_contact_aware_pooling_weight / base_contact_descriptor) fuses max, mean and std with
softmax weights predicted from them and the contact cardinality; an MLP and a sigmoid give the
stability beta.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class LocalAttention(nn.Module):
    """Vector self-attention over each contact's k nearest contacts (masked)."""

    def __init__(self, dim: int, k: int = 16) -> None:
        super().__init__()
        self.k = k
        self.q, self.kk, self.v = (nn.Linear(dim, dim) for _ in range(3))
        self.pos = nn.Sequential(nn.Linear(3, dim), nn.ReLU(), nn.Linear(dim, dim))
        self.attn = nn.Sequential(nn.Linear(dim, dim), nn.ReLU(), nn.Linear(dim, dim))
        self.norm = nn.LayerNorm(dim)

    def forward(self, x: torch.Tensor, pos: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        B, M, _ = x.shape
        k = min(self.k, M)
        d = torch.cdist(pos, pos)
        d = d.masked_fill(~mask[:, None, :], float("inf"))
        idx = d.topk(k, dim=2, largest=False).indices  # [B, M, k]
        flat = (idx + (torch.arange(B, device=x.device) * M)[:, None, None]).reshape(-1)
        nb_valid = mask.reshape(-1)[flat].reshape(B, M, k)

        def gather(t: torch.Tensor) -> torch.Tensor:
            return t.reshape(B * M, -1)[flat].reshape(B, M, k, -1)

        rel = self.pos(pos[:, :, None] - gather(pos))  # [B, M, k, C]
        logits = self.attn(self.q(x)[:, :, None] - gather(self.kk(x)) + rel)
        logits = logits.masked_fill(~nb_valid[..., None], -1e9)
        w = torch.softmax(logits, dim=2)
        out = (w * (gather(self.v(x)) + rel)).sum(dim=2)
        return self.norm(x + out) * mask[..., None]


class DecisionModel(nn.Module):
    def __init__(self, dim: int = 32, layers: int = 2, k: int = 8) -> None:
        super().__init__()
        self.embed = nn.Sequential(nn.Linear(12, dim), nn.ReLU(), nn.Linear(dim, dim))
        self.blocks = nn.ModuleList(LocalAttention(dim, k) for _ in range(layers))
        self.phi = nn.Sequential(nn.Linear(1, 16), nn.ReLU(), nn.Linear(16, 16))
        self.psi = nn.Sequential(nn.Linear(3 * dim + 16, dim), nn.ReLU(), nn.Linear(dim, 3))
        self.head = nn.Sequential(nn.Linear(dim, dim), nn.ReLU(), nn.Linear(dim, 1))

    def forward(self, features: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """features [B, M, 12] (xyz first), mask [B, M] -> logits [B] (beta = sigmoid)."""
        pos = features[..., :3]
        x = self.embed(features) * mask[..., None]
        for block in self.blocks:
            x = block(x, pos, mask)
        m = mask[..., None].float()
        n = m.sum(dim=1).clamp(min=1.0)
        u_mean = (x * m).sum(dim=1) / n
        u_max = x.masked_fill(~mask[..., None], -1e9).amax(dim=1)
        u_max = torch.where(mask.any(dim=1, keepdim=True), u_max, torch.zeros_like(u_max))
        u_std = (((x - u_mean[:, None]) ** 2 * m).sum(dim=1) / n).clamp(min=1e-8).sqrt()
        card = self.phi(torch.log1p(mask.sum(dim=1, keepdim=True).float()))
        w = F.softmax(self.psi(torch.cat([u_max, u_mean, u_std, card], dim=1)), dim=1)
        z = w[:, :1] * u_max + w[:, 1:2] * u_mean + w[:, 2:3] * u_std
        return self.head(z)[:, 0]
