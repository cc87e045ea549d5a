"""The occlusion augmentation cuts contacts by a plane and moves the object context with them."""

import torch

from services.scorer.train import occlude


def _batch(n: int = 64, m: int = 40) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    gen = torch.Generator().manual_seed(1)
    features = torch.zeros(n, m, 12)
    features[..., :3] = torch.randn(n, m, 3, generator=gen) * 0.02
    mask = torch.ones(n, m, dtype=torch.bool)
    object_grasp = torch.cat([torch.zeros(n, 3), torch.full((n, 3), 0.02)], dim=1)
    return features, mask, object_grasp


def test_cut_samples_lose_a_side_and_their_context_follows() -> None:
    features, mask, obj = _batch()
    new_mask, new_obj = occlude(features, mask, obj, torch.Generator().manual_seed(0), 1.0)
    assert not (new_mask & ~mask).any()  # only ever removes contacts
    cut = (new_mask != mask).any(dim=1)
    assert cut.float().mean() > 0.5
    assert new_mask[cut].any(dim=1).all()  # never empties a grasp
    # The kept contacts' mean moves the way the context's centroid moves.
    kept_mean = (features[..., :3] * new_mask[..., None]).sum(1) / new_mask.sum(1, keepdim=True)
    cos = torch.nn.functional.cosine_similarity(kept_mean[cut], new_obj[cut, :3], dim=1)
    assert (cos > 0.5).float().mean() > 0.8
    assert (new_obj[cut, 3:] <= obj[cut, 3:] + 1e-9).all()  # a cut cloud is never wider


def test_probability_zero_changes_nothing() -> None:
    features, mask, obj = _batch()
    new_mask, new_obj = occlude(features, mask, obj, torch.Generator().manual_seed(0), 0.0)
    assert torch.equal(new_mask, mask) and torch.equal(new_obj, obj)
