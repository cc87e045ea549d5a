"""Training and evaluation of the decision model from trial records.

The HOI of each trial is recomputed from its record: the object mesh from its spec at the
recorded pose (ground truth is fine here: this is training/evaluation data), sampled into a
surface cloud, against the hand at the recorded grasp. Training follows the paper (BCE, AdamW
with weight decay 0.05, cosine schedule, Gaussian noise on coordinates and normals) except
for the learning rate and noise level, which the CLI sets (see the model card).
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from services.scorer.hoi import (
    DELTA_D_M,
    MAX_CONTACTS,
    extract_hoi,
    grasp_frames,
    squeeze_target,
)
from services.scorer.model import FORMAT, DecisionModel, ModelConfig

# Object clouds are what perception would deliver of the object (see `object_cloud`), at its
# voxel (3 mm), so contact counts and the cloud's extent mean the same in training as in a
# served request. "mesh" (the complete surface, sampled at the same density) is kept for
# comparison: it knows the bottom and the occluded sides that no camera sees.
OBJECT_SPACING_M = 0.003
OBJECT_SAMPLES_MAX = 16384
OBJECT_CLOUD = "rendered"
# A clutter trial's object cloud -> the perception segmentation that makes it: the instance
# perception makes of the object with the Euclidean clusters it served when the data was made
# ("perceived", what F was trained on, so its caches rebuild the same), with the crease
# segmentation it serves now ("perceived_crease", H), or the ground-truth rendered pixels
# ("rendered", no segmentation).
CLUTTER_SEGMENTS: dict[str, str | None] = {"perceived": "euclidean",
                                           "perceived_crease": "crease", "rendered": None}
CLUTTER_SEGMENT = "perceived"


def check_clutter_segment(segment: str) -> None:
    """Raises ValueError naming the accepted clutter segments unless ``segment`` is one."""
    if segment not in CLUTTER_SEGMENTS:
        raise ValueError(f"clutter segment '{segment}': expected one of "
                         f"{', '.join(CLUTTER_SEGMENTS)}")


def hoi_cache_version(clutter_segment: str = CLUTTER_SEGMENT) -> str:
    """What a cached HOI dataset was built with; a cache made otherwise is rebuilt."""
    return (f"hoi/7 uncapped-counts object-context grasp-frame random-subset "
            f"delta_d={DELTA_D_M} spacing={OBJECT_SPACING_M} max_contacts={MAX_CONTACTS} "
            f"cloud={OBJECT_CLOUD} clutter-segment={clutter_segment}")


HOI_CACHE_VERSION = hoi_cache_version()


@dataclass
class HoiDataset:
    features: np.ndarray  # float32 [N, M, 12]
    mask: np.ndarray  # bool [N, M]
    labels: np.ndarray  # float32 [N]
    hands: np.ndarray  # str [N]
    cgr_probability: np.ndarray  # float32 [N], NaN where the record predates the field
    up_grasp: np.ndarray  # float32 [N, 3], world +z in each trial's grasp frame
    object_grasp: np.ndarray  # float32 [N, 6], object centroid and extent (m), grasp frame
    # int32 [N], |X| before the cut to M contacts (None: the kept contacts, mask.sum)
    counts: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.counts is None:
            self.counts = self.mask.sum(axis=1).astype(np.int32)

    def subset(self, keep: np.ndarray) -> HoiDataset:
        return HoiDataset(self.features[keep], self.mask[keep], self.labels[keep],
                          self.hands[keep], self.cgr_probability[keep], self.up_grasp[keep],
                          self.object_grasp[keep], self.counts[keep])

    def __len__(self) -> int:
        return len(self.labels)


def read_shards(paths: list[Path]) -> list[dict[str, Any]]:
    """The trial records of the JSONL shards ``paths``, in order."""
    return [json.loads(line) for path in paths
            for line in path.read_text().splitlines() if line.strip()]


def load_records(root: Path) -> list[dict[str, Any]]:
    """Every trial record of a root's ``<hand>/shard_*.jsonl`` shards, in path order."""
    return read_shards(sorted(root.glob("*/shard_*.jsonl")))


def record_groups(records: list[dict[str, Any]]) -> dict[tuple, list[int]]:
    """Record indices per (hand, object, object pose): one HOI batch each."""
    groups: dict[tuple, list[int]] = defaultdict(list)
    for i, r in enumerate(records):
        key = (r["hand"], r["object_kind"], r["object_seed"], tuple(r["object_position_m"]),
               tuple(r["object_orientation_xyzw"]),
               json.dumps(r.get("neighbours", []), sort_keys=True))
        groups[key].append(i)
    return groups


def object_cloud(kind: str, seed: int, position_m: tuple, orientation_xyzw: tuple,
                 source: str = OBJECT_CLOUD, neighbours: list[dict[str, Any]] | None = None,
                 segment: str = CLUTTER_SEGMENT) -> tuple[np.ndarray, np.ndarray]:
    """Points [N, 3] and unit normals [N, 3] of a recorded object at its pose, world frame.

    ``rendered``: the object alone on the table as the default camera rig sees it, fused the
    way perception fuses a request's views (back-projected object pixels, 3 mm voxels, no
    points within TABLE_BAND_M of the table top, outliers removed, k-NN normals toward the
    seeing camera); the pixels are picked by the renderer's segmentation (ground truth is
    fine here: this is training/evaluation data). ``neighbours`` (a clutter trial's other
    objects, as `TrialRecord.neighbours`) stand at their poses and hide what they hide; with
    ``segment="perceived"`` the cloud is the instance perception makes of the object among
    them (`datagen.perceived_segment`: merged with a neighbour, or split, as served).
    ``mesh``: the complete surface sampled,
    one point per OBJECT_SPACING_M squared of area, with face normals."""
    from adavlg.codecs import quat_xyzw_to_matrix
    from sim_harness.objects import ObjectSpec, build_asset
    from sim_harness.splits import object_split

    spec = ObjectSpec(kind, seed, object_split(kind, seed))
    if source == "rendered":
        from services.scorer.datagen import (
            add_neighbours,
            perceived_segment,
            rendered_object_cloud,
        )
        from sim_harness.world import World

        with World() as world:
            body = world.add_object(spec, position_m, orientation_xyzw)
            add_neighbours(world, neighbours or [])
            check_clutter_segment(segment)
            segmentation = CLUTTER_SEGMENTS[segment]
            if neighbours and segmentation is not None:
                return perceived_segment(world, body, segmentation)
            return rendered_object_cloud(world, body)
    if neighbours:
        raise ValueError("a clutter trial's object cloud is rendered (source='rendered')")
    if source != "mesh":
        raise ValueError(f"object cloud source '{source}': expected 'rendered' or 'mesh'")
    T = np.eye(4)
    T[:3, :3] = quat_xyzw_to_matrix(np.array(orientation_xyzw))
    T[:3, 3] = position_m
    mesh = build_asset(spec).mesh().copy().apply_transform(T)
    n = int(np.clip(mesh.area / OBJECT_SPACING_M ** 2, 256, OBJECT_SAMPLES_MAX))
    pts, faces = mesh.sample(n, return_index=True, seed=0)
    return np.asarray(pts), np.asarray(mesh.face_normals[faces])


def _group_cloud(key: tuple, source: str = OBJECT_CLOUD, segment: str = CLUTTER_SEGMENT,
                 ) -> tuple[np.ndarray, np.ndarray]:
    kind, seed, pos, quat, neighbours = key
    return object_cloud(kind, seed, pos, quat, source=source,
                        neighbours=json.loads(neighbours), segment=segment)


def build_dataset(records: list[dict[str, Any]], workers: int = 2,
                  source: str = OBJECT_CLOUD, closing: bool = False,
                  clutter_segment: str = CLUTTER_SEGMENT) -> HoiDataset:
    """The HOI of every record against its object cloud from ``source`` (see
    `object_cloud`). The clouds (rendered: ~0.15 s per object pose) are made by ``workers``
    processes; progress goes to stderr. ``closing``: 3 more channels per contact, where its
    hand point moves toward the squeeze target (`hoi.squeeze_target`; features [N, M, 15])."""
    from concurrent.futures import ProcessPoolExecutor
    from functools import partial

    from services.hands.registry import load_hand

    groups = record_groups(records)
    # every hand's shard s saw the same object (or scene): one cloud serves them all
    scenes = list(dict.fromkeys(key[1:] for key in groups))
    made: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
    with ProcessPoolExecutor(max(1, workers)) as pool:
        clouds_made = pool.map(partial(_group_cloud, source=source, segment=clutter_segment),
                               scenes, chunksize=8)
        for i, (key, cloud) in enumerate(zip(scenes, clouds_made, strict=True)):
            made[key] = cloud
            if (i + 1) % 100 == 0 or i + 1 == len(scenes):
                print(f"\r  object clouds {i + 1}/{len(scenes)}", end="", file=sys.stderr,
                      flush=True)
    if groups:
        print(file=sys.stderr)
    clouds = [made[key[1:]] for key in groups]
    feats, masks, ups, objs, counts = [], [], [], [], []
    order: list[int] = []
    for ((hand_name, *_), idx), (pts, nrm) in zip(groups.items(), clouds, strict=True):
        try:
            hand = load_hand(hand_name)
        except KeyError as exc:  # e.g. a user hand's records on a machine without that hand
            raise KeyError(f"trials of hand '{hand_name}': {exc.args[0]}; add the hand "
                           "first (`adavlg hands add`)") from exc
        frames = grasp_frames(hand, [records[i]["grasp_type"] for i in idx],
                              np.array([records[i]["width_m"] for i in idx]))
        q = np.array([records[i]["q_full"] for i in idx])
        q_closing = squeeze_target(q, np.array([records[i]["q_preshape"] for i in idx])) \
            if closing else None
        hoi = extract_hoi(hand, np.array([records[i]["T_world_base"] for i in idx]), q,
                          frames, pts, nrm, q_closing=q_closing)
        feats.append(hoi.channels())
        masks.append(hoi.mask)
        ups.append(hoi.up_grasp)
        objs.append(hoi.object_grasp)
        counts.append(hoi.counts)
        order.extend(idx)
    recs = [records[i] for i in order]
    if not recs:
        return HoiDataset(np.zeros((0, 64, 15 if closing else 12), np.float32),
                          np.zeros((0, 64), bool),
                          np.zeros(0, np.float32), np.zeros(0, "<U1"), np.zeros(0, np.float32),
                          np.zeros((0, 3), np.float32), np.zeros((0, 6), np.float32))
    return HoiDataset(np.concatenate(feats), np.concatenate(masks),
                      np.array([r["label"] for r in recs], np.float32),
                      np.array([r["hand"] for r in recs]),
                      np.array([r.get("cgr_probability", np.nan) for r in recs], np.float32),
                      np.concatenate(ups), np.concatenate(objs), np.concatenate(counts))


def concat_datasets(parts: list[HoiDataset]) -> HoiDataset:
    """One dataset of several (e.g. several trial roots), field by field."""
    from dataclasses import fields

    return HoiDataset(*(np.concatenate([getattr(d, f.name) for d in parts])
                        for f in fields(HoiDataset)))


def foreign_objects(records: list[dict[str, Any]], split: str = "train") -> list[tuple]:
    """(kind, seed, owning split) of every recorded object outside ``split``: held-out and
    validation objects must never reach training."""
    from sim_harness.splits import object_split

    objects = {(r["object_kind"], int(r["object_seed"])) for r in records}
    objects |= {(nb["kind"], int(nb["seed"])) for r in records for nb in r.get("neighbours", [])}
    return sorted((k, s, object_split(k, s)) for k, s in objects
                  if object_split(k, s) != split)


def save_dataset(ds: HoiDataset, path: Path, version: str = HOI_CACHE_VERSION) -> None:
    """Written beside ``path`` and renamed over it: a reader (another training process) sees
    the old cache or the new one, never half a file."""
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npz")
    np.savez_compressed(tmp, features=ds.features, mask=ds.mask, labels=ds.labels,
                        hands=ds.hands, cgr_probability=ds.cgr_probability,
                        up_grasp=ds.up_grasp, object_grasp=ds.object_grasp, counts=ds.counts,
                        version=np.array(version))
    os.replace(tmp, path)


def load_dataset(path: Path) -> HoiDataset:
    with np.load(path, allow_pickle=False) as z:
        return HoiDataset(z["features"], z["mask"], z["labels"], z["hands"],
                          z["cgr_probability"], z["up_grasp"], z["object_grasp"],
                          z.get("counts"))


OBJECT_SIGMA_M = 0.005  # training noise on the object centroid and extent


def augment(features: torch.Tensor, mask: torch.Tensor, gen: torch.Generator,
            coord_sigma_m: float = 0.005, normal_sigma: float = 0.02) -> torch.Tensor:
    """The paper's training noise: Gaussian on coordinates (m) and on normals."""
    noise = torch.zeros_like(features)
    for sl, sigma in ((slice(0, 3), coord_sigma_m), (slice(6, 9), coord_sigma_m),
                      (slice(3, 6), normal_sigma), (slice(9, 12), normal_sigma)):
        noise[..., sl] = torch.randn(features[..., sl].shape, generator=gen) * sigma
    return (features + noise) * mask[..., None]


def reflect(features: torch.Tensor, up_grasp: torch.Tensor, object_grasp: torch.Tensor,
            gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Each sample mirrored at random in x (swapping the closing sides) and in y. Rigid-body
    contact with isotropic friction is mirror-symmetric, so the mirrored grasp -- hand,
    object and gravity reflected together -- holds iff the original does: labels are kept.
    A new hand is often a mirror image of a known one in part (thumb on the other side, a
    left hand), which is what the leave-one-hand-out models must bridge."""
    sign = torch.where(torch.rand(len(features), 2, generator=gen) < 0.5, -1.0, 1.0)
    s = torch.ones(len(features), features.shape[-1])  # 12, or 15 with closing channels
    s[:, 0::3], s[:, 1::3] = sign[:, :1], sign[:, 1:]
    u = torch.ones(len(features), 3)
    u[:, :2] = sign
    o = torch.ones(len(features), 6)
    o[:, :2] = sign  # the centroid reflects; the extent does not
    return features * s[:, None], up_grasp * u, object_grasp * o


def occlude(features: torch.Tensor, mask: torch.Tensor, object_grasp: torch.Tensor,
            gen: torch.Generator, probability: float) -> tuple[torch.Tensor, torch.Tensor]:
    """A neighbour or the view hides one side of the object: with ``probability`` a sample
    loses every contact beyond a random plane (normal d, at a = -0.5..2 standard deviations
    of the cloud along d from its centroid), and its object context moves as a cloud cut by
    that plane would. Random contact dropout thins a cloud evenly; a cluttered scene's segment
    is cut. The context follows the truncated-normal moments along d: the centroid moves by
    -lambda * Sigma d / sigma_d and the variance along d shrinks by kappa, with
    lambda = phi(a) / Phi(a), kappa = 1 - a lambda - lambda^2 (diagonal Sigma from the RMS
    extent). A sample that would lose every contact is left whole (the label is of a grasp
    that touches)."""
    n = len(features)
    d = F.normalize(torch.randn(n, 3, generator=gen), dim=1)
    a = torch.rand(n, generator=gen) * 2.5 - 0.5
    centre, var = object_grasp[:, :3], object_grasp[:, 3:].clamp(min=1e-6) ** 2
    sd = (var * d ** 2).sum(dim=1).sqrt()  # the cloud's spread along d (m)
    normal = torch.distributions.Normal(0.0, 1.0)
    lam = normal.log_prob(a).exp() / normal.cdf(a).clamp(min=1e-6)
    kappa = (1 - a * lam - lam ** 2).clamp(min=0.05, max=1.0)
    along = ((features[..., :3] - centre[:, None]) * d[:, None]).sum(dim=2)
    keep = mask & (along <= (a * sd)[:, None])
    cut = (torch.rand(n, generator=gen) < probability) & keep.any(dim=1)
    sigma_d = var * d  # Sigma d, diagonal Sigma
    new_centre = centre - (lam / sd)[:, None] * sigma_d
    new_var = (var - ((1 - kappa) / sd ** 2)[:, None] * sigma_d ** 2).clamp(min=1e-8)
    new_obj = torch.cat([new_centre, new_var.sqrt()], dim=1)
    return (torch.where(cut[:, None], keep, mask),
            torch.where(cut[:, None], new_obj, object_grasp))


# Graded outcomes of a trial beside its label (`ModelConfig.outcome_heads`): the object lifted
# and moved less than (translation m, rotation deg) relative to the hand. The label is
# (0.05, 30); the last bound only asks that the object came up at all. A trial near the
# label's bounds and one far from them teach the same label but different outcomes.
OUTCOME_THRESHOLDS = ((0.015, 8.0), (0.025, 15.0), (0.10, 60.0), (np.inf, np.inf))


def outcome_labels(records: list[dict[str, Any]]) -> np.ndarray:
    """float32 [N, len(OUTCOME_THRESHOLDS)]: 1 where a record's object lifted (the
    perturbation/2 rise) and stayed within each bound, NaN where the record has no rise
    (an older protocol): no target there."""
    from sim_harness.trials import LIFT_M, MIN_RISE_FRACTION

    t = np.array([r["translation_m"] for r in records], np.float64)[:, None]
    rot = np.array([r["rotation_deg"] for r in records], np.float64)[:, None]
    rise = np.array([r.get("rise_m", np.nan) for r in records], np.float64)[:, None]
    bounds = np.array(OUTCOME_THRESHOLDS, np.float64)
    held = (rise >= MIN_RISE_FRACTION * LIFT_M) & (t < bounds[:, 0]) & (rot < bounds[:, 1])
    return np.where(np.isnan(rise), np.nan, held).astype(np.float32)


LABEL_WEIGHTS = ("balanced", "natural")


def loss_weights(labels: np.ndarray, hands: np.ndarray, label_weights: str = "balanced",
                 ) -> np.ndarray:
    """Per-sample loss weights: every hand weighs the same (the hands have different amounts
    of data). ``balanced``: within each hand positives and negatives weigh the same too (the
    data has 10-60 % positives depending on the hand), so beta is a probability under a 50 %
    prior. ``natural``: each hand's trials weigh alike, so beta estimates the chance that a
    mapper candidate like this one holds -- what a client thresholding beta at 0.5 expects."""
    if label_weights not in LABEL_WEIGHTS:
        raise ValueError(f"label weights '{label_weights}': expected one of {LABEL_WEIGHTS}")
    w = np.zeros(len(labels), np.float32)
    for h in np.unique(hands):
        of_hand = hands == h
        if label_weights == "natural":
            w[of_hand] = 1.0 / of_hand.sum()
            continue
        for sel in (of_hand & (labels > 0.5), of_hand & (labels <= 0.5)):
            if sel.any():
                w[sel] = 1.0 / sel.sum()
    return w * len(labels) / max(w.sum(), 1e-12)


def dataset_sha256(ds: HoiDataset) -> str:
    """The arrays a model learns from, hashed: equal digests train equal models."""
    h = hashlib.sha256()
    for a in (ds.features, ds.mask, ds.labels, ds.up_grasp, ds.object_grasp, ds.counts):
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype}{a.shape}".encode())
        h.update(a.data)
    h.update("\0".join(ds.hands.tolist()).encode())
    return h.hexdigest()


def training_run_key(ds: HoiDataset, settings: dict[str, Any]) -> str:
    """What decides a training run's weights: its data and every setting."""
    return hashlib.sha256((dataset_sha256(ds) + json.dumps(settings, sort_keys=True,
                                                           default=str)).encode()).hexdigest()


def _save_checkpoint(path: Path, run_key: str, epochs_done: int, model: DecisionModel,
                     opt: torch.optim.Optimizer, sched: Any, gen: torch.Generator) -> None:
    tmp = path.with_name(path.name + ".tmp")
    torch.save({"run_key": run_key, "epochs_done": epochs_done, "model": model.state_dict(),
                "optimizer": opt.state_dict(), "scheduler": sched.state_dict(),
                "generator": gen.get_state(), "torch_rng": torch.get_rng_state()}, tmp)
    os.replace(tmp, path)  # a kill mid-write leaves the previous epoch's checkpoint


def _load_checkpoint(path: Path, run_key: str) -> dict[str, Any] | None:
    """The checkpoint of this very run, or None (absent, unreadable or another run's)."""
    if not path.exists():
        return None
    try:
        blob = torch.load(path, weights_only=True, map_location="cpu")
    except Exception as exc:  # a torn or foreign file: train from the start
        print(f"  {path}: unreadable checkpoint ({type(exc).__name__}), starting over",
              file=sys.stderr)
        return None
    if not isinstance(blob, dict) or blob.get("run_key") != run_key:
        print(f"  {path}: checkpoint of other data or settings, starting over", file=sys.stderr)
        return None
    return blob


def train_model(ds: HoiDataset, epochs: int = 40, batch: int = 128, lr: float = 1e-3,
                weight_decay: float = 0.05, seed: int = 0,
                config: ModelConfig | None = None, coord_sigma_m: float = 0.005,
                contact_dropout: float = 0.0, mirror: bool = False,
                occlusion: float = 0.0, label_weights: str = "balanced",
                outcomes: np.ndarray | None = None,
                outcome_weight: float = 0.5, checkpoint: Path | None = None,
                run_key: str = "") -> DecisionModel:
    """``contact_dropout``: each training sample loses a random fraction (uniform in [0, this])
    of its contacts, as a partial or noisy object cloud would lose them. ``mirror``: each
    sample is reflected at random in the grasp frame's yz and/or xz plane (see `reflect`).
    ``occlusion``: the probability that a sample is cut by a random plane (see `occlude`).
    ``label_weights``: see `loss_weights`. ``outcomes`` [N, config.outcome_heads] (see
    `outcome_labels`; NaN = no target): the extra heads' targets, their mean BCE added to the
    label's with ``outcome_weight``. ``checkpoint``: the run's state after each epoch goes
    there, and a run with the same ``run_key`` (`training_run_key`) resumes from it,
    giving the weights an uninterrupted run gives."""
    torch.manual_seed(seed)
    gen = torch.Generator().manual_seed(seed)
    model = DecisionModel(config)
    heads = model.config.outcome_heads
    if heads and (outcomes is None or outcomes.shape != (len(ds), heads)):
        raise ValueError(f"a model with {heads} outcome heads needs outcomes of shape "
                         f"({len(ds)}, {heads}), not "
                         f"{None if outcomes is None else outcomes.shape}")
    if not heads and outcomes is not None:
        raise ValueError("outcomes given for a model without outcome heads (outcome_heads=0)")
    OUT = torch.from_numpy(np.nan_to_num(outcomes, nan=0.0)) if heads else None
    OUT_KNOWN = torch.from_numpy(~np.isnan(outcomes)).float() if heads else None
    opt = torch.optim.AdamW(model.parameters(), lr=lr, weight_decay=weight_decay)
    steps = epochs * max(1, -(-len(ds) // batch))
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=steps)
    M = model.config.max_contacts  # the dataset's first M contacts: the model's cut
    X = torch.from_numpy(np.ascontiguousarray(ds.features[:, :M]))
    Mk = torch.from_numpy(np.ascontiguousarray(ds.mask[:, :M]))
    U = torch.from_numpy(ds.up_grasp)
    OBJ = torch.from_numpy(ds.object_grasp)
    Y = torch.from_numpy(ds.labels)
    C = torch.from_numpy(ds.counts.astype(np.float32))
    W = torch.from_numpy(loss_weights(ds.labels, ds.hands, label_weights))
    start = 0
    blob = _load_checkpoint(checkpoint, run_key) if checkpoint is not None else None
    if blob is not None:
        model.load_state_dict(blob["model"])
        opt.load_state_dict(blob["optimizer"])
        sched.load_state_dict(blob["scheduler"])
        gen.set_state(blob["generator"])
        torch.set_rng_state(blob["torch_rng"])
        start = int(blob["epochs_done"])
        print(f"  resuming {checkpoint} after epoch {start}/{epochs}", file=sys.stderr)
    t0 = time.monotonic()
    for epoch in range(start, epochs):
        perm = torch.randperm(len(ds), generator=gen)
        total = 0.0
        model.train()
        for s in range(0, len(ds), batch):
            b = perm[s:s + batch]
            m = Mk[b]
            if contact_dropout > 0:
                rate = torch.rand(len(b), 1, generator=gen) * contact_dropout
                m = m & (torch.rand(m.shape, generator=gen) >= rate)
            x, u, o = X[b], U[b], OBJ[b]
            if occlusion > 0:
                m, o = occlude(x, m, o, gen, occlusion)
            if mirror:
                x, u, o = reflect(x, u, o, gen)
            # a perceived cloud is partial: its centroid and extent are off by some mm
            o = o + torch.randn(o.shape, generator=gen) * OBJECT_SIGMA_M
            # the uncapped count thins with the kept contacts, as a sparser cloud's would
            c = C[b] * m.sum(dim=1) / Mk[b].sum(dim=1).clamp(min=1)
            logits = model(augment(x, m, gen, coord_sigma_m), m, u, o, c, outcomes=bool(heads))
            if heads:
                logits, graded = logits[:, 0], logits[:, 1:]
            loss = F.binary_cross_entropy_with_logits(logits, Y[b], weight=W[b])
            if heads:
                known = OUT_KNOWN[b] * W[b][:, None]
                loss = loss + outcome_weight * F.binary_cross_entropy_with_logits(
                    graded, OUT[b], weight=known, reduction="sum") / known.sum().clamp(min=1e-9)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            total += float(loss.detach()) * len(b)
        if checkpoint is not None:
            _save_checkpoint(checkpoint, run_key, epoch + 1, model, opt, sched, gen)
        print(f"\r  epoch {epoch + 1}/{epochs}  loss {total / len(ds):.4f}  "
              f"{time.monotonic() - t0:5.0f} s", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    model.eval()
    return model


@torch.no_grad()
def predict(model: DecisionModel, features: np.ndarray, mask: np.ndarray,
            up_grasp: np.ndarray, object_grasp: np.ndarray | None = None,
            contact_counts: np.ndarray | None = None, batch: int = 128) -> np.ndarray:
    """beta for every candidate (``contact_counts``: |X| before the cut to M, as
    `HoiBatch.counts`; a model with ``uncapped_count`` refuses to run without). Candidates
    are batched by contact count and each batch cut to its longest contact set (the padding
    is masked out anyway): the cost follows the contacts rather than the padded width.
    Attention costs |X|^2, so batches of 128 rather than a request's whole 512 let the
    sparsely touching candidates run narrow (the model stage 1.7x faster on service-like
    requests; per-call overhead dominates below 64)."""
    n = len(features)
    beta = np.zeros(n, np.float32)
    if n == 0:
        return beta
    if model.config.uncapped_count and contact_counts is None:
        raise ValueError("this decision model needs contact_counts (config.uncapped_count)")
    if features.shape[-1] > model.n_features:
        # a dataset built with the closing channels scores plain models too: they are last
        features = features[..., :model.n_features]
    # HOI kept to more contacts than the model takes: its first ones are the model's cut
    cut = model.config.max_contacts
    features, mask = features[:, :cut], mask[:, :cut]
    counts = mask.sum(axis=1)
    order = np.argsort(counts, kind="stable")
    for s in range(0, n, batch):
        idx = order[s:s + batch]
        width = max(int(counts[idx].max()), 1)
        m = mask[idx]
        if m[:, width:].any():  # contacts not packed first: keep the full padded width
            width = m.shape[1]
        logits = model(torch.from_numpy(np.ascontiguousarray(features[idx, :width])),
                       torch.from_numpy(np.ascontiguousarray(m[:, :width])),
                       torch.from_numpy(np.ascontiguousarray(up_grasp[idx])),
                       None if object_grasp is None else
                       torch.from_numpy(np.ascontiguousarray(object_grasp[idx])),
                       None if contact_counts is None else
                       torch.from_numpy(np.asarray(contact_counts)[idx].astype(np.float32)))
        beta[idx] = torch.sigmoid(logits).numpy()
    return beta


def roc_auc(scores: np.ndarray, labels: np.ndarray) -> float:
    """The chance that a random positive scores above a random negative, ties counting half
    (Mann-Whitney with mid-ranks): an analytic score that is 0 for many grasps must not be
    ranked by the order the trials come in."""
    from scipy.stats import rankdata

    pos, neg = scores[labels > 0.5], scores[labels <= 0.5]
    if len(pos) == 0 or len(neg) == 0:
        return float("nan")
    ranks = rankdata(np.concatenate([pos, neg]), method="average")  # 1-based
    return float((ranks[:len(pos)].sum() - len(pos) * (len(pos) + 1) / 2) / (len(pos) * len(neg)))


def evaluate(beta: np.ndarray, ds: HoiDataset) -> dict[str, dict[str, float]]:
    rows = {}
    for h in sorted(set(ds.hands.tolist())):
        sel = ds.hands == h
        rows[h] = {"trials": int(sel.sum()),
                   "accuracy": float(np.mean((beta[sel] > 0.5) == (ds.labels[sel] > 0.5))),
                   "auc": roc_auc(beta[sel], ds.labels[sel]),
                   "positive_rate": float(ds.labels[sel].mean())}
    return rows


def force_closure_score(ds: HoiDataset) -> np.ndarray:
    """Analytic baseline: Nguyen's two-contact antipodal test on the extracted contacts.

    For every pair of contacts (c_i, c_j) with inward normals -n_i, -n_j, the pair closes at
    friction mu iff both normals lie within atan(mu) of the line c_i -> c_j; the score is the
    cosine of the smaller of the two angles of the best pair (1 = perfectly antipodal).
    """
    if len(ds) == 0:  # nothing to score (reshape(0, -1) below would be ambiguous)
        return np.zeros(0, np.float32)
    p = ds.features[..., 0:3]
    n = ds.features[..., 3:6]
    d = p[:, None, :, :] - p[:, :, None, :]  # c_j - c_i, [N, M, M, 3]
    d /= np.linalg.norm(d, axis=-1, keepdims=True) + 1e-9
    cos_i = np.einsum("nimk,nik->nim", d, -n)  # inward normal at i along i -> j
    cos_j = np.einsum("nimk,nmk->nim", -d, -n)  # inward normal at j along j -> i
    both = np.minimum(cos_i, cos_j)
    valid = ds.mask[:, :, None] & ds.mask[:, None, :]
    both = np.where(valid, both, -1.0)
    return both.reshape(len(ds), -1).max(axis=1).clip(-1, 1)


def cached_dataset(root: Path, closing: bool = False,
                   clutter_segment: str = CLUTTER_SEGMENT) -> HoiDataset:
    """The HOI dataset of a split's shards, cached in ``root/hoi.npz`` (with the closing
    channels: ``hoi_closing.npz``; clutter trials segmented otherwise than `CLUTTER_SEGMENT`:
    ``hoi[_closing]_<segment>.npz``) until a shard changes."""
    check_clutter_segment(clutter_segment)
    name = "hoi_closing" if closing else "hoi"
    if clutter_segment != CLUTTER_SEGMENT:
        name += f"_{clutter_segment}"
    cache = root / f"{name}.npz"
    version = hoi_cache_version(clutter_segment)
    shards = list(root.glob("*/shard_*.jsonl"))
    if cache.is_file() and shards and cache.stat().st_mtime > max(
            p.stat().st_mtime for p in shards):
        with np.load(cache, allow_pickle=False) as z:
            current = "version" in z and str(z["version"]) == version
        if current:
            return load_dataset(cache)
    ds = build_dataset(load_records(root), closing=closing, clutter_segment=clutter_segment)
    save_dataset(ds, cache, version)
    return ds


def train_with_card(ds: HoiDataset, hands: list[str], out: Path, config: ModelConfig,
                    epochs: int, lr: float, evals: dict[str, HoiDataset],
                    provenance: dict[str, Any], coord_sigma_m: float = 0.005,
                    contact_dropout: float = 0.0, mirror: bool = False,
                    occlusion: float = 0.0, label_weights: str = "balanced",
                    seed: int = 0, outcomes: np.ndarray | None = None) -> dict[str, Any]:
    """Train on ``hands`` of ``ds``, save the weights and a model card beside them: data per
    hand, configuration, and accuracy per hand on the training fit and on each evaluation
    split (reported only: nothing is chosen on them here). ``seed``: initial weights,
    batch order and augmentation draws. ``outcomes``: per trial of ``ds``, the graded
    outcomes a model with ``config.outcome_heads`` trains its extra heads on."""
    from dataclasses import asdict

    from services.scorer.model import save_model

    of_hands = np.isin(ds.hands, hands)
    train = ds.subset(of_hands)
    run_outcomes = None if outcomes is None else outcomes[of_hands]
    run_key = training_run_key(train, {
        "format": FORMAT, "hands": hands, "config": asdict(config), "epochs": epochs,
        "lr": lr, "seed": seed, "coord_sigma_m": coord_sigma_m,
        "contact_dropout": contact_dropout, "mirror": mirror, "occlusion": occlusion,
        "label_weights": label_weights,
        "outcomes": None if run_outcomes is None else hashlib.sha256(
            np.ascontiguousarray(run_outcomes).data).hexdigest(),
        "evals": {name: dataset_sha256(d) for name, d in sorted(evals.items())}})
    card_path = out.with_suffix(".json")
    if out.exists() and card_path.exists():
        try:
            done = json.loads(card_path.read_text())
        except (OSError, ValueError):
            done = {}
        if done.get("run_key") == run_key:  # a rerun of a suite skips what it finished
            print(f"  {out}: already trained on this data with these settings", file=sys.stderr)
            return done
    checkpoint = out.with_suffix(".ckpt")
    out.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    model = train_model(train, epochs=epochs, lr=lr, config=config,
                        coord_sigma_m=coord_sigma_m, contact_dropout=contact_dropout,
                        mirror=mirror, occlusion=occlusion, label_weights=label_weights,
                        seed=seed, outcomes=run_outcomes, checkpoint=checkpoint,
                        run_key=run_key)
    save_model(model, out)
    scored = {"train_fit": train, **evals}
    card = {
        "weights": str(out), "format": FORMAT, "hands": hands,
        "split": "train", "training_seconds": round(time.monotonic() - t0, 1),
        "data_per_hand": {h: {"trials": int((train.hands == h).sum()),
                              "positives": int(train.labels[train.hands == h].sum())}
                          for h in hands},
        "trials": len(train), "config": asdict(config), "epochs": epochs, "lr": lr,
        "seed": seed, "run_key": run_key,
        "optimizer": "AdamW, weight decay 0.05, cosine schedule, batch 128",
        "loss": "BCE, every hand weighted alike; " + (
            "positives and negatives balanced per hand (beta under a 50 % prior)"
            if label_weights == "balanced" else
            "each hand's trials weighted alike (beta: the chance a candidate like it holds)"),
        "label_weights": label_weights,
        "augmentation": f"Gaussian noise {coord_sigma_m * 1000:g} mm on coordinates, 0.02 on "
                        "normals" + (f"; up to {contact_dropout:.0%} of the contacts dropped"
                                     if contact_dropout > 0 else "")
                        + ("; random reflections in the grasp frame's x and y" if mirror
                           else "")
                        + (f"; {occlusion:.0%} of the samples cut by a random plane (contacts "
                           "beyond it dropped, object context moved)" if occlusion > 0 else "")
                        + (f"; {OBJECT_SIGMA_M * 1000:g} mm on the object centroid and extent"
                           if config.object_context else ""),
        **provenance,
        "eval": {name: evaluate(predict(model, d.features, d.mask, d.up_grasp,
                                        d.object_grasp, d.counts), d)
                 for name, d in scored.items() if len(d)},
    }
    tmp = card_path.with_name(card_path.name + ".tmp")
    tmp.write_text(json.dumps(card, indent=2) + "\n")
    os.replace(tmp, card_path)
    checkpoint.unlink(missing_ok=True)
    return card
