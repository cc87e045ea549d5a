"""Object and scene splits (binding: /work/shared/reference/benchmarks.md).

| split      | random_urdfs | procedural seeds | scene seeds   |
|------------|--------------|------------------|---------------|
| train      | 000–799      | 0–9999           | 0–999,999     |
| validation | 800–899      | 10000–19999      | 0–999,999     |
| heldout    | 900–999      | ≥ 20000          | ≥ 1,000,000   |

Every generator takes a split name and raises `SplitError` rather than mix splits.
"""

from __future__ import annotations

SPLITS: tuple[str, ...] = ("train", "validation", "heldout")

# Half-open [start, stop) index ranges.
RANDOM_URDF_RANGES: dict[str, tuple[int, int]] = {
    "train": (0, 800),
    "validation": (800, 900),
    "heldout": (900, 1000),
}
# Every seed ≥ 20000 is held out; samplers draw held-out objects from 20000–29999 so that the
# held-out pool is as finite (and as cacheable) as the other two.
PROCEDURAL_SEED_RANGES: dict[str, tuple[int, int]] = {
    "train": (0, 10_000),
    "validation": (10_000, 20_000),
    "heldout": (20_000, 30_000),
}
HELDOUT_SCENE_SEED_MIN = 1_000_000
SCENE_SEED_MAX = 2**31 - 1


class SplitError(ValueError):
    """An object or scene was requested outside the split it was declared in."""


def check_split(split: str) -> str:
    if split not in SPLITS:
        raise SplitError(f"unknown split {split!r}; expected one of {SPLITS}")
    return split


def random_urdf_split(index: int) -> str:
    """The split that owns `pybullet_data/random_urdfs/NNN`."""
    for split, (start, stop) in RANDOM_URDF_RANGES.items():
        if start <= index < stop:
            return split
    raise SplitError(f"random_urdf index {index} is outside 0–999")


def procedural_split(seed: int) -> str:
    """The split that owns a procedural object seed (seeds ≥ 20000 are all held out)."""
    if seed < 0:
        raise SplitError(f"procedural seed {seed} is negative")
    for split, (start, stop) in PROCEDURAL_SEED_RANGES.items():
        if start <= seed < stop or (split == "heldout" and seed >= start):
            return split
    raise AssertionError("unreachable: the ranges cover every non-negative seed")


def object_split(kind: str, seed: int) -> str:
    """The split that owns an object of ``kind`` with ``seed`` (a random_urdf index for
    kind "random_urdf", a procedural seed otherwise)."""
    return random_urdf_split(seed) if kind == "random_urdf" else procedural_split(seed)


def scene_seed_split_ok(split: str, seed: int) -> bool:
    check_split(split)
    if not 0 <= seed <= SCENE_SEED_MAX:
        return False
    return (seed >= HELDOUT_SCENE_SEED_MIN) == (split == "heldout")


def check_scene_seed(split: str, seed: int) -> int:
    """Held-out scenes use seeds ≥ 1,000,000; train/validation scenes use seeds below it."""
    if not scene_seed_split_ok(split, seed):
        rule = (
            f"≥ {HELDOUT_SCENE_SEED_MIN:,}"
            if split == "heldout"
            else f"in [0, {HELDOUT_SCENE_SEED_MIN:,})"
        )
        raise SplitError(f"scene seed {seed} is not allowed for split {split!r}: must be {rule}")
    return seed
