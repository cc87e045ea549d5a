"""Grounding in a perceived scene (DESIGN §5.5, paper eqs. prior_object_semantic_refine and
prior_functional_cgr_alignment): object phrase -> instance, part phrase -> per-point part
probability u_fun, and the functional CGRs A^O.

The embedded default reads each instance's shape with a small point network trained here on
training-split procedural objects (`adavlg perception train-grounding`): an object category per
instance and a part per point. A phrase is matched to the category and part names by MiniLM
similarity, and colour words to the instance's mean colour. A client's masks, or a bigger
open-vocabulary segmenter, replace the network behind the same interface.
"""

from __future__ import annotations

import functools
import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from services.perception.cgr import CgrOptions, SceneCgrs

CATEGORIES: tuple[str, ...] = ("mug", "cup", "bowl", "bottle", "pan", "hammer", "knife",
                               "spatula", "screwdriver", "box", "can", "ball", "other")
# How a category is said when it is matched to a phrase (the name alone is ambiguous: "pan").
CATEGORY_PHRASES: dict[str, str] = {"pan": "frying pan", "box": "box", "can": "can",
                                    "other": "an unknown object"}
PARTS: tuple[str, ...] = ("body", "handle", "rim", "base", "cap", "head", "blade", "shaft",
                          "lid")
POINTS_PER_INSTANCE = 384
Embed = Callable[[list[str]], np.ndarray]  # texts -> unit vectors [n, D]
BASE_FEATURES = 7  # x, y, z in the instance frame (m), normal (3), distance from the z axis (m)
# + local shape of the 16 nearest support points (linearity, planarity, scattering, spread in
# cm, normal agreement) + height and radial distance as fractions of the instance's largest
SHAPE_FEATURES = 7
FEATURES = BASE_FEATURES + SHAPE_FEATURES
SUPPORT_POINTS = 1024  # neighbourhoods are taken among this many points, in training and serving
NEIGHBOURS = 16
SERVED_WEIGHTS = Path(__file__).resolve().parents[2] / "data" / "grounding" / "models" / \
    "grounding.pt"
# Named colours (sRGB 0-255) for "the red mug"; the instance's mean colour is matched in Lab-ish
# space by plain RGB distance, which is enough for saturated simulator and product colours.
COLOURS: dict[str, tuple[int, int, int]] = {
    "red": (200, 40, 40), "green": (50, 160, 60), "blue": (40, 70, 200),
    "yellow": (220, 200, 40), "orange": (230, 130, 30), "purple": (130, 50, 160),
    "pink": (230, 130, 170), "brown": (120, 80, 40), "black": (25, 25, 25),
    "white": (235, 235, 235), "grey": (128, 128, 128), "gray": (128, 128, 128),
}


def instance_frame(points_m: np.ndarray, table_z_m: float) -> np.ndarray:
    """[4, 4] T_world_instance: origin at the xy centroid on the table, x along the major
    horizontal axis (PCA), z up. Yaw-invariant; the x sign is arbitrary (training flips it)."""
    xy = points_m[:, :2] - points_m[:, :2].mean(axis=0)
    cov = xy.T @ xy / max(len(xy), 1)
    w, v = np.linalg.eigh(cov)
    major = v[:, int(np.argmax(w))]
    T = np.eye(4)
    T[:2, 0] = major
    T[:2, 1] = [-major[1], major[0]]
    T[:2, 3] = points_m[:, :2].mean(axis=0)
    T[2, 3] = table_z_m
    return T


def base_features(points_m: np.ndarray, normals: np.ndarray, table_z_m: float) -> np.ndarray:
    """float32 [N, BASE_FEATURES] of one instance's points in its instance frame."""
    T = instance_frame(points_m, table_z_m)
    R, t = T[:3, :3], T[:3, 3]
    local = (points_m - t) @ R
    n = normals @ R
    radial = np.linalg.norm(local[:, :2], axis=1, keepdims=True)
    return np.concatenate([local, n, radial], axis=1).astype(np.float32)


def shape_features(base: np.ndarray, support: np.ndarray) -> np.ndarray:
    """float32 [N, SHAPE_FEATURES] of ``base`` points from their NEIGHBOURS nearest points of
    ``support`` (both base features): what a thin handle, a flat blade or a wall look like
    locally, which the pooled context alone does not resolve."""
    from scipy.spatial import cKDTree

    k = min(NEIGHBOURS, len(support))
    _, nn_idx = cKDTree(support[:, :3]).query(base[:, :3], k=k)
    nn_idx = np.asarray(nn_idx).reshape(len(base), k)
    nb = support[nn_idx, :3].astype(np.float64)  # [N, k, 3]
    centred = nb - nb.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", centred, centred) / k
    lam = np.clip(np.linalg.eigvalsh(cov)[:, ::-1], 0.0, None)  # descending
    l1 = lam[:, 0] + 1e-12
    normal_agreement = np.linalg.norm(support[nn_idx, 3:6].mean(axis=1), axis=1)
    height = base[:, 2] / max(float(support[:, 2].max()), 1e-3)
    radial = base[:, 6] / max(float(support[:, 6].max()), 1e-3)
    return np.stack([(lam[:, 0] - lam[:, 1]) / l1, (lam[:, 1] - lam[:, 2]) / l1, lam[:, 2] / l1,
                     100.0 * np.sqrt(lam.sum(axis=1)), normal_agreement, height, radial],
                    axis=1).astype(np.float32)


def with_shape_features(base: np.ndarray, seed: int = 0) -> np.ndarray:
    """[N, FEATURES]: base features and their shape features over a SUPPORT_POINTS subset
    (the density training data was stored at, so served and trained features agree)."""
    rng = np.random.default_rng(seed)
    support = base if len(base) <= SUPPORT_POINTS else base[
        rng.choice(len(base), SUPPORT_POINTS, replace=False)]
    return np.concatenate([base, shape_features(base, support)], axis=1)


def instance_features(points_m: np.ndarray, normals: np.ndarray, table_z_m: float,
                      ) -> np.ndarray:
    """float32 [N, FEATURES] of one instance's points (`base_features` + `shape_features`)."""
    return with_shape_features(base_features(points_m, normals, table_z_m))


def sample_indices(n: int, k: int, rng: np.random.Generator) -> np.ndarray:
    return rng.choice(n, size=k, replace=n < k)


class GroundingNet(nn.Module):
    """PointNet with a global context: per-point MLP, max-pool, category head on the pooled
    feature, part head on each point's feature concatenated with the pooled one."""

    def __init__(self, width: int = 64) -> None:
        super().__init__()
        self.config = {"width": width, "features": FEATURES, "categories": list(CATEGORIES),
                       "parts": list(PARTS)}
        self.local = nn.Sequential(nn.Linear(FEATURES, width), nn.ReLU(),
                                   nn.Linear(width, 2 * width), nn.ReLU())
        self.globe = nn.Sequential(nn.Linear(2 * width, 4 * width), nn.ReLU())
        self.category = nn.Sequential(nn.Linear(4 * width, 2 * width), nn.ReLU(),
                                      nn.Linear(2 * width, len(CATEGORIES)))
        self.part = nn.Sequential(nn.Linear(6 * width, 2 * width), nn.ReLU(),
                                  nn.Linear(2 * width, len(PARTS)))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """x [B, N, FEATURES] -> category logits [B, C], part logits [B, N, P]."""
        h = self.local(x)
        g = self.globe(h).max(dim=1).values
        per_point = torch.cat([h, g[:, None, :].expand(-1, h.shape[1], -1)], dim=2)
        return self.category(g), self.part(per_point)


def save_model(model: GroundingNet, path: Path, card: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"config": model.config, "state_dict": model.state_dict()}, path)
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    path.with_suffix(".json").write_text(json.dumps({**card, "sha256": digest}, indent=1) + "\n")


def load_model(path: Path) -> GroundingNet:
    blob = torch.load(path, map_location="cpu", weights_only=True)
    config = blob.get("config", {})
    if (config.get("categories") != list(CATEGORIES) or config.get("parts") != list(PARTS)
            or config.get("features") != FEATURES):
        raise ValueError(f"{path}: a grounding model for other categories, parts or features "
                         f"({config}); retrain it with `adavlg perception train-grounding`")
    model = GroundingNet(int(config["width"]))
    model.load_state_dict(blob["state_dict"])
    model.eval()
    return model


@dataclass(frozen=True)
class InstanceReading:
    """What the network reads off one instance."""

    instance_id: int
    category_probabilities: np.ndarray  # [C]
    part_probabilities: np.ndarray  # [n_points, P], every point of the instance
    mean_rgb: np.ndarray  # [3] 0-255


def read_instances(model: GroundingNet, points_m: np.ndarray, normals: np.ndarray,
                   colors: np.ndarray, instance_ids: np.ndarray, table_z_m: float,
                   samples: int = 4, seed: int = 0) -> list[InstanceReading]:
    """Category and per-point part probabilities of every instance. Category: mean over
    ``samples`` random point subsets; parts: every point, scored in chunks of the subset size
    with the same pooled context."""
    rng = np.random.default_rng(seed)
    out = []
    ids = [int(i) for i in np.unique(instance_ids) if i > 0]
    with torch.no_grad():
        for inst in ids:
            rows = np.flatnonzero(instance_ids == inst)
            feats = instance_features(points_m[rows], normals[rows], table_z_m)
            picks = np.stack([sample_indices(len(rows), POINTS_PER_INSTANCE, rng)
                              for _ in range(samples)])
            cat_logits, _ = model(torch.from_numpy(feats[picks]))
            cat = torch.softmax(cat_logits, dim=1).mean(dim=0).numpy()
            # Parts for every point: each point's own MLP with the pooled feature of each
            # subset, averaged over the subsets (one subset's max-pool alone is noisy).
            h_all = model.local(torch.from_numpy(feats)[None]).expand(samples, -1, -1)
            g = model.globe(model.local(torch.from_numpy(feats[picks]))).max(dim=1).values
            per_point = torch.cat([h_all, g[:, None, :].expand(-1, h_all.shape[1], -1)], dim=2)
            parts = torch.softmax(model.part(per_point), dim=2).mean(dim=0).numpy()
            rgb = colors[rows].astype(np.float64).mean(axis=0) if len(colors) else np.zeros(3)
            out.append(InstanceReading(inst, cat, parts, rgb))
    return out


def colour_words(phrase: str) -> list[str]:
    words = phrase.lower().replace(",", " ").split()
    return [w for w in words if w in COLOURS]


def colour_likelihood(mean_rgb: np.ndarray, colour: str) -> float:
    """exp(-d / 80) of the RGB distance to the named colour, in (0, 1]."""
    d = float(np.linalg.norm(mean_rgb - np.asarray(COLOURS[colour], np.float64)))
    return float(np.exp(-d / 80.0))


# Below this cosine similarity a phrase names none of the known categories (an open-set word
# such as "zorblat"): the category then says nothing and colour decides, else the instance
# the network is least sure is a known category ("other").
MIN_CATEGORY_SIMILARITY = 0.35
MIN_PART_SIMILARITY = 0.5
PHRASE_TEMPERATURE = 0.05
DELTA_FUN = 0.5  # paper delta_fun: a CGR is functional when u_fun at its contact exceeds it
MIN_PART_POINTS = 20  # fewer points on a part: no CGRs are sampled on it alone
PART_CGR_OPTIONS = CgrOptions()  # its width window
PART_SLICE_M = 0.01
PART_CGR_PROBABILITY = 0.5
PART_APPROACH_TILTS_DEG = (0.0, -45.0, 45.0)
# A slice's extreme along one axis, at the middle of the other, can lie in empty space (a
# box's top and one side seen: an L-shaped section); such a pinch has nothing under the finger.
PART_CONTACT_MAX_M = 0.01
MIN_FUNCTIONAL_CGRS = 8  # none on the part: the MIN_FUNCTIONAL_CGRS nearest to it are kept
_FILLER = frozenset(["the", "a", "an", "this", "that", "my", "your", "object", "thing", "one"])


@dataclass(frozen=True)
class Grounding:
    instance_id: int
    confidence: float
    category: str  # what the network reads the chosen instance as
    part: str  # the part name the phrase was matched to; "" = the whole object
    rows: np.ndarray  # scene point indices of the instance
    part_probabilities: np.ndarray  # [len(rows)] u_fun per instance point
    cgr_rows: np.ndarray  # indices into ``cgrs`` (else the scene's) of those on the part
    part_cgrs: SceneCgrs  # CGRs sampled on the part alone (point_indices into the scene)
    note: str  # what a client should know (fallbacks taken), "" when none
    cgrs: SceneCgrs | None = None  # the chosen instance's own CGRs, when resampled


def _softmax(x: np.ndarray, temperature: float) -> np.ndarray:
    z = np.exp((x - x.max()) / temperature)
    return z / z.sum()


@functools.lru_cache(maxsize=8)
def name_vectors(embed: Embed, names: tuple[str, ...]) -> np.ndarray:
    """The fixed category and part names, embedded once per embedder (not per request)."""
    return embed(list(names))


def phrase_categories(phrase: str, embed: Embed) -> np.ndarray | None:
    """p(category | phrase) over CATEGORIES by MiniLM similarity; None when the phrase names
    no known category (its best similarity is below MIN_CATEGORY_SIMILARITY)."""
    words = [w for w in phrase.lower().split() if w not in COLOURS and w not in _FILLER]
    if not words:
        return None
    names = tuple(CATEGORY_PHRASES.get(c, c) for c in CATEGORIES)
    sims = name_vectors(embed, names) @ embed([" ".join(words)])[0]
    sims[CATEGORIES.index("other")] = -1.0  # never named: it is what unnamed objects are
    if sims.max() < MIN_CATEGORY_SIMILARITY:
        return None
    return _softmax(sims, PHRASE_TEMPERATURE)


WHOLE_OBJECT_PHRASES = frozenset(["whole", "the whole object", "all", "any"])


def phrase_part(phrase: str, embed: Embed) -> str:
    """The PARTS name a part phrase means ("" = the whole object or an unknown part)."""
    text = phrase.strip().lower()
    if not text or text in WHOLE_OBJECT_PHRASES:
        return ""
    words = text.split()
    for w in words:
        if w in PARTS:
            return w
    sims = name_vectors(embed, PARTS) @ embed([text])[0]
    return PARTS[int(np.argmax(sims))] if sims.max() >= MIN_PART_SIMILARITY else ""


def sample_part_cgrs(points_m: np.ndarray, part_rows: np.ndarray, instance_rows: np.ndarray,
                     instance_id: int, slice_m: float = PART_SLICE_M) -> SceneCgrs:
    """Pinches across a part's own cross-sections (paper's functional CGRs, sampled on the
    part). The scene sampler pairs a contact with the farthest surface of its instance along
    the normal, which for a mug's handle is the far wall of the body, and a thin part's
    normals are poor: here the part is cut into slices along its main axis, and each slice
    gives one CGR per cross-section axis, across the slice (baseline), approached from the
    side facing away from the rest of the object."""
    if len(part_rows) < MIN_PART_POINTS:
        return SceneCgrs.empty()
    pts = points_m[part_rows].astype(np.float64)
    centre = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)
    along = vt[0]
    t = (pts - centre) @ along
    bins = np.floor((t - t.min()) / slice_m).astype(np.int64)
    nb = int(bins.max()) + 1
    count = np.bincount(bins, minlength=nb).astype(np.float64)
    mean = np.stack([np.bincount(bins, pts[:, k], nb) for k in range(3)], 1) / \
        np.maximum(count, 1)[:, None]
    d = pts - mean[bins]
    d -= np.outer(d @ along, along)  # the cross-section plane
    cov = np.zeros((nb, 3, 3))
    np.add.at(cov, bins, np.einsum("ni,nj->nij", d, d))
    cov /= np.maximum(count, 1)[:, None, None]
    _, vecs = np.linalg.eigh(cov)  # ascending: [:, :, 0] ~ along, then the section's axes
    axes = np.stack([vecs[:, :, 1], vecs[:, :, 2]], axis=1)  # [nb, 2, 3]
    proj = np.einsum("ni,nai->na", d, axes[bins])  # [n, 2]
    lo = np.full((nb, 2), np.inf)
    hi = np.full((nb, 2), -np.inf)
    np.minimum.at(lo, bins, proj)
    np.maximum.at(hi, bins, proj)
    width = hi - lo  # [nb, 2]
    rest = points_m[np.setdiff1d(instance_rows, part_rows)].astype(np.float64)
    away_from = rest.mean(axis=0) if len(rest) else points_m[instance_rows].mean(axis=0)
    # CGR k of slice b: baseline along axis k, approach along the other axis, toward the rest
    b_idx, k_idx = np.meshgrid(np.arange(nb), np.arange(2), indexing="ij")
    b_idx, k_idx = b_idx.ravel(), k_idx.ravel()
    w = width[b_idx, k_idx]
    ok = (count[b_idx] >= 5) & (w >= PART_CGR_OPTIONS.min_width_m) & \
        (w <= PART_CGR_OPTIONS.max_width_m)
    b_idx, k_idx, w = b_idx[ok], k_idx[ok], w[ok]
    if not len(w):
        return SceneCgrs.empty()
    baseline = axes[b_idx, k_idx]
    mid = mean[b_idx] + (0.5 * (lo[b_idx, k_idx] + hi[b_idx, k_idx]))[:, None] * baseline
    inward = away_from - mid
    inward -= np.sum(inward * baseline, axis=1, keepdims=True) * baseline
    norm = np.linalg.norm(inward, axis=1, keepdims=True)
    fallback = axes[b_idx, 1 - k_idx]
    first = np.where(norm > 1e-6, inward / np.maximum(norm, 1e-9), fallback)
    # The mapper needs room for the palm: the same pinch approached at PART_APPROACH_TILTS_DEG
    # about the baseline, the straight one most probable.
    other = np.cross(baseline, first)
    tilts = np.radians(np.asarray(PART_APPROACH_TILTS_DEG))
    around = (np.cos(tilts)[None, :, None] * first[:, None] +
              np.sin(tilts)[None, :, None] * other[:, None])  # [m, T, 3]
    # and from above: "down" in the plane perpendicular to the baseline (table-top parts)
    down = np.array([0.0, 0.0, -1.0]) + baseline[:, 2:3] * baseline  # minus (down . b) b
    down_norm = np.linalg.norm(down, axis=1, keepdims=True)
    down = np.where(down_norm > 0.3, down / np.maximum(down_norm, 1e-9), first)
    approach = np.concatenate([around, down[:, None]], axis=1).reshape(-1, 3)
    tilts = np.append(tilts, 0.0)
    reps = len(tilts)
    contact = np.repeat(mid - 0.5 * w[:, None] * baseline, reps, axis=0)
    # the contact's nearest part point stands for it (u_fun, the viewer)
    from scipy.spatial import cKDTree

    gap_m, nearest = cKDTree(pts).query(contact)
    centred = 1 - np.abs(np.arange(nb) - (nb - 1) / 2)[b_idx] / max(nb / 2, 1)
    prob = (PART_CGR_PROBABILITY * (0.5 + 0.5 * centred))[:, None] * np.cos(tilts / 2)[None]
    return SceneCgrs(contact.astype(np.float32), approach.astype(np.float32),
                     np.repeat(baseline, reps, axis=0).astype(np.float32),
                     np.repeat(w, reps).astype(np.float32), prob.ravel().astype(np.float32),
                     np.full(len(contact), instance_id, np.int32),
                     part_rows[nearest].astype(np.int64)).take(gap_m <= PART_CONTACT_MAX_M)


def ground(readings: list[InstanceReading], instance_ids: np.ndarray,
           cgr_instance_ids: np.ndarray, cgr_point_indices: np.ndarray, object_phrase: str,
           part_phrase: str, embed: Embed, instance_id: int = 0,
           points_m: np.ndarray | None = None,
           instance_cgrs: Callable[[int], SceneCgrs] | None = None) -> Grounding:
    """Choose the instance (``instance_id`` when the client named one) and its functional
    CGRs: the CGRs on the part and, given the scene's points, CGRs sampled on the part alone
    (`sample_part_cgrs`). The CGRs on the part are taken from the scene's
    (``cgr_instance_ids``, ``cgr_point_indices``), or from ``instance_cgrs(instance_id)``, the
    chosen instance's own, when given. ``embed``: texts -> unit vectors. Raises LookupError
    when the scene has no instance (or not the named one)."""
    if not readings:
        raise LookupError("the scene has no object instance to ground in")
    ids = np.array([r.instance_id for r in readings])
    notes = []
    if instance_id:
        if instance_id not in ids:
            raise LookupError(f"instance {instance_id} is not in the scene (instances: "
                              f"{', '.join(map(str, ids))})")
        k, confidence = int(np.flatnonzero(ids == instance_id)[0]), 1.0
    else:
        cats = np.stack([r.category_probabilities for r in readings])  # [I, C]
        wanted = phrase_categories(object_phrase, embed)
        if wanted is None:
            notes.append(f"'{object_phrase}' names no object category the grounding model "
                         "knows; chose by colour, else the least known object")
            score = cats[:, CATEGORIES.index("other")] + 1e-3
        else:
            score = cats @ wanted + 1e-6
        for colour in colour_words(object_phrase):
            score = score * np.array([colour_likelihood(r.mean_rgb, colour) for r in readings])
        k = int(np.argmax(score))
        confidence = float(score[k] / score.sum())
    reading = readings[k]
    rows = np.flatnonzero(instance_ids == reading.instance_id)
    part = phrase_part(part_phrase, embed)
    if part:
        u_fun = reading.part_probabilities[:, PARTS.index(part)]
    else:
        u_fun = np.ones(len(rows))
        if part_phrase.strip() and part_phrase.strip().lower() not in WHOLE_OBJECT_PHRASES:
            notes.append(f"part '{part_phrase}' is not one the grounding model knows; the whole "
                         "object was used")
    own = instance_cgrs(int(reading.instance_id)) if instance_cgrs is not None else None
    if own is not None:
        cgr_instance_ids, cgr_point_indices = own.instance_ids, own.point_indices
    on_instance = np.flatnonzero(cgr_instance_ids == reading.instance_id)
    # u_fun at each CGR's contact point (its index into the scene cloud)
    where = np.full(len(instance_ids), -1, np.int64)
    where[rows] = np.arange(len(rows))
    idx = cgr_point_indices[on_instance]
    valid = (idx >= 0) & (idx < len(instance_ids))
    u = np.zeros(len(on_instance))
    local = np.where(valid, where[np.clip(idx, 0, len(where) - 1)], -1)
    u[local >= 0] = u_fun[local[local >= 0]]
    functional = on_instance[u > DELTA_FUN]
    on_part = SceneCgrs.empty()
    if part and points_m is not None:
        on_part = sample_part_cgrs(points_m, rows[u_fun > DELTA_FUN], rows,
                                   int(reading.instance_id))
    found = len(functional) + len(on_part)
    if part and found == 0 and len(on_instance):
        order = np.argsort(-u, kind="stable")[:MIN_FUNCTIONAL_CGRS]
        functional = on_instance[order]
        notes.append(f"no CGR lies on the {part}; the {len(functional)} nearest to it were "
                     "kept")
    category = CATEGORIES[int(np.argmax(reading.category_probabilities))]
    return Grounding(int(reading.instance_id), round(confidence, 4), category, part, rows,
                     u_fun.astype(np.float32), functional, on_part, "; ".join(notes), own)
