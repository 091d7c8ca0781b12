"""Labelled training and test clouds sampled from part-box shapes, with domain randomisation.

Each leaf part becomes a surface: a plain box, a rounded box (all edges rounded) or a cylinder /
stadium along its longest axis (both inside the part's box, so the box stays the right answer).
All parts of one label in a shape share a style (all legs cylinders, say). Surface covered by
another part is not sampled (``uncovered``): a leg's top face glued under the seat, and the patch of
the seat's face under it, lie on the same spot with two labels, and no scan sees either. (Until
2026-12-16 they were sampled: 1.4% of a test cloud's points and 39% of the bundled segmenter's
wrong labels, a coin toss that it lost on 46% of them and the nearest-true-surface oracle on 42%;
``CloudConfig.keep_covered`` brings them back.) Then, in order:
non-uniform density (a random exponential density gradient; in training, sometimes the same
expected point count per part instead of per area, as StructureNet's part-sampled clouds with
their 1,000 points per part have), missing regions (random plane cuts
and sphere holes, each removing a bounded fraction), Gaussian surface noise, uniform outliers in
the bounding box (labelled "other"), an optional anisotropic stretch (training only: it has no
exact box counterpart for rotated parts), a random yaw about the up axis (y), a random isotropic
scale and a translation. ``CloudTransform`` records yaw, scale and translation so the true shape
can be moved into the cloud's frame (``transform_shape``).

Labels per point: ``semantic`` = class index into ``leaf_classes(taxonomy)`` plus one (0 = other),
``leaf`` = index into ``shape.leaves()`` (the instance id; -1 for outliers), ``part`` = index into
``shape.parts()`` pre-order (-1 for outliers).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from structedit.box import sample_box_surfaces
from structedit.quaternion import quat_mul, quat_to_matrix
from structedit.shape import Part, Shape
from structedit.taxonomy import Taxonomy

STYLES = ("box", "rounded", "cylinder")
COVER_TOLERANCE = 1e-4  # a surface point this close to another part's solid, or inside it, is covered


@lru_cache(maxsize=None)
def leaf_classes(taxonomy: Taxonomy) -> tuple[str, ...]:
    """Full paths of the taxonomy's leaf labels in taxonomy order; class c + 1 is path c (0 = other)."""
    return tuple(p for p in taxonomy.paths if taxonomy.is_leaf(p))


@dataclass(frozen=True)
class CloudConfig:
    """Domain randomisation of the sampled clouds (lengths in units of the unit-sphere shapes)."""

    n_points: int = 2048
    style_probs: tuple[float, float, float] = (0.4, 0.3, 0.3)  # box, rounded, cylinder
    density: float = 2.0  # density ~ exp(a * p.v), a ~ U(0, density), v a random direction
    missing_prob: float = 0.5  # chance of 1-2 missing regions
    missing_max_fraction: float = 0.08  # each region removes at most this fraction of the surface
    noise_max: float = 0.008  # Gaussian noise sigma ~ U(0, noise_max)
    outlier_max_fraction: float = 0.02  # outliers ~ U(0, this) of the points
    yaw_max: float = math.radians(45)  # yaw ~ U(-yaw_max, yaw_max) about y
    scale_range: tuple[float, float] = (0.5, 2.0)  # isotropic scale, log-uniform
    shift_max: float = 0.5  # translation ~ U(-shift_max, shift_max)^3
    anisotropic: float = 0.0  # per-axis stretch ~ U(1 - a, 1 + a) (training only)
    part_balance: float = 0.0  # chance of the same expected point count per part (training only)
    keep_covered: bool = False  # also sample the surface covered by other parts (the protocol before 2026-12-16)


@dataclass(frozen=True)
class CloudTransform:
    """``cloud = scale * R_y(yaw) @ shape_point + translation``."""

    yaw: float = 0.0
    scale: float = 1.0
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def rotation(self) -> np.ndarray:
        """(3, 3) rotation about y."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])

    def apply(self, points: np.ndarray) -> np.ndarray:
        """points: (N, 3) -> (N, 3)."""
        return self.scale * points @ self.rotation().T + np.asarray(self.translation)


@dataclass
class LabelledCloud:
    """points (N, 3) float32; semantic, leaf, part (N,) int64; the transform from the shape's frame;
    the surface each leaf was sampled from: styles (L,) indices into ``STYLES`` and roundness (L,)
    (``sample_part_surfaces`` resamples them, noiseless, from the leaves' boxes); covered (N,) bool:
    sampled from surface that another part covers (only with ``CloudConfig.keep_covered``)."""

    points: np.ndarray
    semantic: np.ndarray
    leaf: np.ndarray
    part: np.ndarray
    transform: CloudTransform
    styles: np.ndarray
    roundness: np.ndarray
    covered: np.ndarray


def transform_shape(shape: Shape, transform: CloudTransform) -> Shape:
    """A copy of ``shape`` moved into a cloud's frame (boxes rotated, scaled and moved)."""
    out = shape.copy()
    half = transform.yaw / 2
    q_yaw = np.array([math.cos(half), 0.0, math.sin(half), 0.0])
    for _, part in out.walk():
        box = part.box.copy()
        box[:3] = transform.apply(box[None, :3])[0]
        box[3:6] *= transform.scale
        box[6:10] = quat_mul(q_yaw, box[6:10])
        part.box = box
    return out


def leaf_labels(shape: Shape) -> tuple[list[Part], np.ndarray, np.ndarray]:
    """The leaves, their class indices (L,) (1-based, 0 if not a leaf class) and part indices (L,)."""
    classes = {p: c + 1 for c, p in enumerate(leaf_classes(shape.taxonomy))}
    leaves, cls, part_idx = [], [], []
    for k, (path, part) in enumerate(shape.walk()):
        if part.is_leaf:
            leaves.append(part)
            cls.append(classes.get(path, 0))
            part_idx.append(k)
    return leaves, np.asarray(cls, dtype=np.int64), np.asarray(part_idx, dtype=np.int64)


def _rounding(boxes: np.ndarray, styles: np.ndarray, roundness: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which axes of each part's surface are rounded, and the rounding radius.

    boxes: (M, 10); styles: (M,) indices into ``STYLES``; roundness: (M,) -> axes (M, 3) bool, radius (M,).
    A rounded box rounds all three axes by ``roundness`` times its smallest half extent; a cylinder
    rounds the two axes across its longest one by the smaller of their half extents (a stadium
    where they differ); a box rounds none.
    """
    half = boxes[:, 3:6] / 2
    axes = np.zeros((len(boxes), 3), dtype=bool)
    radius = np.zeros(len(boxes))
    rounded = styles == STYLES.index("rounded")
    axes[rounded] = True
    radius[rounded] = roundness[rounded] * half[rounded].min(axis=1)
    cyl = np.flatnonzero(styles == STYLES.index("cylinder"))
    long_axis = half[cyl].argmax(axis=1)
    axes[cyl] = True
    axes[cyl, long_axis] = False
    cross = np.where(axes[cyl], half[cyl], np.inf)
    radius[cyl] = cross.min(axis=1)
    return axes, radius


def sample_part_surfaces(boxes: np.ndarray, styles: np.ndarray, n: int, rng: np.random.Generator,
                         roundness: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Points on the shaped surfaces of the parts (each inside its box).

    boxes: (M, 10); styles: (M,) indices into ``STYLES``; roundness: (M,) in (0, 1], the rounding
    radius of ``rounded`` parts as a fraction of their smallest half extent (default 1).
    Returns points (n, 3), box index (n,).
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 10)
    points, idx = sample_box_surfaces(boxes, n, int(rng.integers(2**31)))
    rot = quat_to_matrix(boxes[:, 6:10])  # (M, 3, 3), columns = box axes
    local = np.einsum("nji,nj->ni", rot[idx], points - boxes[idx, :3])  # (n, 3) in the box frame
    roundness = np.ones(len(boxes)) if roundness is None else np.asarray(roundness)
    axes, radius = _rounding(boxes, np.asarray(styles), roundness)
    inner = boxes[idx, 3:6] / 2 - radius[idx, None] * axes[idx]  # (n, 3)
    core = np.clip(local, -inner, inner)
    offset = local - core
    norm = np.linalg.norm(offset, axis=1)
    push = norm > 1e-12
    local[push] = core[push] + radius[idx[push], None] * offset[push] / norm[push, None]
    return np.einsum("nij,nj->ni", rot[idx], local) + boxes[idx, :3], idx


def _solid_sdf(local: np.ndarray, half: np.ndarray, axes: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Signed distance to a shaped solid from |coordinates| in its box frame (negative inside).

    local: (..., 3) absolute coordinates; half: (..., 3) half extents; axes (..., 3), radius (...):
    its rounding (``_rounding``) -> (...).
    """
    q = local - (half - radius[..., None] * axes)  # beyond the unrounded core
    q_round = np.where(axes, q, -np.inf)  # the rounded axes collapse into one distance to the rounded core
    round_out = np.linalg.norm(np.where(axes, np.maximum(q, 0), 0), axis=-1)
    d_round = np.where(axes.any(axis=-1), round_out + np.minimum(q_round.max(axis=-1), 0) - radius, -np.inf)
    w = np.concatenate([d_round[..., None], np.where(axes, -np.inf, q)], axis=-1)  # (..., 4)
    return np.linalg.norm(np.maximum(w, 0), axis=-1) + np.minimum(w.max(axis=-1), 0)


def _box_frame(points: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """points (N, 3), boxes (M, 10) -> (M, N, 3) absolute coordinates of the points in each box's frame."""
    rot = quat_to_matrix(boxes[:, 6:10])  # (M, 3, 3), columns = box axes
    return np.abs(np.matmul(points[None] - boxes[:, None, :3], rot))


def part_sdf(points: np.ndarray, boxes: np.ndarray, styles: np.ndarray, roundness: np.ndarray) -> np.ndarray:
    """Signed distance of each point to each part's shaped solid (negative inside).

    points: (N, 3); boxes: (M, 10); styles, roundness: (M,) as in ``sample_part_surfaces`` -> (N, M).
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 10)
    axes, radius = _rounding(boxes, np.asarray(styles), np.asarray(roundness, dtype=np.float64))
    local = _box_frame(points, boxes)  # (M, N, 3)
    return _solid_sdf(local, boxes[:, None, 3:6] / 2, axes[:, None], radius[:, None]).T


def uncovered(points: np.ndarray, idx: np.ndarray, boxes: np.ndarray, styles: np.ndarray,
              roundness: np.ndarray, tolerance: float = COVER_TOLERANCE) -> np.ndarray:
    """(N,) bool, False for surface points of part ``idx`` that lie in or on another part's solid
    (within ``tolerance`` of it). Each solid lies inside its box, so only the (point, other part)
    pairs within the box grown by ``tolerance`` need its signed distance.

    points: (N, 3) noiseless surface samples; idx: (N,) their part; boxes, styles, roundness: (M,) the parts.
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 10)
    local = _box_frame(points, boxes)  # (M, N, 3)
    half = boxes[:, 3:6] / 2
    near = (local <= half[:, None] + tolerance).all(axis=2)  # (M, N)
    near[idx, np.arange(len(points))] = False
    part, point = np.nonzero(near)
    axes, radius = _rounding(boxes, np.asarray(styles), np.asarray(roundness, dtype=np.float64))
    inside = _solid_sdf(local[part, point], half[part], axes[part], radius[part]) <= tolerance
    keep = np.ones(len(points), dtype=bool)
    keep[point[inside]] = False
    return keep


def _missing_mask(points: np.ndarray, rng: np.random.Generator, cfg: CloudConfig) -> np.ndarray:
    """(M,) bool, True for points kept after the random plane cuts and sphere holes."""
    keep = np.ones(len(points), dtype=bool)
    if rng.random() >= cfg.missing_prob:
        return keep
    for _ in range(int(rng.integers(1, 3))):
        fraction = rng.uniform(0.01, cfg.missing_max_fraction)
        if rng.random() < 0.5:  # plane cut: remove the points beyond a plane
            v = rng.normal(size=3)
            score = points @ (v / np.linalg.norm(v))
        else:  # sphere hole around a surface point
            score = -np.linalg.norm(points - points[rng.integers(len(points))], axis=1)
        keep &= score < np.quantile(score, 1 - fraction)
    return keep


def side_cut(points: np.ndarray, share: float, rng: np.random.Generator) -> np.ndarray:
    """(N,) bool, True for the points of an upright cloud (N, 3), y up, kept when the ``share`` of
    them farthest along a random horizontal direction is cut off: a scan that missed that side."""
    centred = points - points.mean(axis=0)
    angle = rng.uniform(0, 2 * np.pi)
    along = centred @ np.array([np.cos(angle), 0.0, np.sin(angle)])
    return along <= np.quantile(along, 1 - share)


def make_cloud(shape: Shape, rng: np.random.Generator, cfg: CloudConfig = CloudConfig()) -> LabelledCloud:
    """A randomised labelled cloud of ``cfg.n_points`` points sampled from ``shape``'s leaves."""
    leaves, cls, part_idx = leaf_labels(shape)
    boxes = np.stack([p.box for p in leaves])
    label_style = {c: rng.choice(len(STYLES), p=cfg.style_probs) for c in np.unique(cls)}
    styles = np.array([label_style[c] for c in cls])
    n = cfg.n_points
    n_out = int(round(rng.uniform(0, cfg.outlier_max_fraction) * n))
    roundness = rng.uniform(0.3, 1.0, len(boxes))
    pool, idx = sample_part_surfaces(boxes, styles, 3 * n, rng, roundness)
    covered = ~uncovered(pool, idx, boxes, styles, roundness)
    if not cfg.keep_covered:
        pool, idx, covered = pool[~covered], idx[~covered], covered[~covered]
    keep = _missing_mask(pool, rng, cfg)
    pool, idx, covered = pool[keep], idx[keep], covered[keep]
    v = rng.normal(size=3)
    weight = np.exp(rng.uniform(0, cfg.density) * pool @ (v / np.linalg.norm(v)))
    if cfg.part_balance > 0 and rng.random() < cfg.part_balance:
        weight /= np.bincount(idx)[idx]
    choice = rng.choice(len(pool), size=n - n_out, replace=len(pool) < n - n_out, p=weight / weight.sum())
    points, idx, covered = pool[choice], idx[choice], covered[choice]
    points = points + rng.normal(size=points.shape) * rng.uniform(0, cfg.noise_max)
    lo, hi = points.min(axis=0), points.max(axis=0)
    pad = 0.05 * (hi - lo)
    outliers = rng.uniform(lo - pad, hi + pad, size=(n_out, 3))
    points = np.concatenate([points, outliers])
    leaf = np.concatenate([idx, np.full(n_out, -1)])
    covered = np.concatenate([covered, np.zeros(n_out, dtype=bool)])
    if cfg.anisotropic > 0:
        points = points * rng.uniform(1 - cfg.anisotropic, 1 + cfg.anisotropic, size=3)
    lo_s, hi_s = cfg.scale_range
    transform = CloudTransform(
        yaw=float(rng.uniform(-cfg.yaw_max, cfg.yaw_max)),
        scale=float(math.exp(rng.uniform(math.log(lo_s), math.log(hi_s)))),
        translation=tuple(float(t) for t in rng.uniform(-cfg.shift_max, cfg.shift_max, 3)),
    )
    points = transform.apply(points)
    order = rng.permutation(n)
    leaf = leaf[order]
    has = leaf >= 0
    semantic = np.where(has, cls[leaf.clip(0)], 0)
    part = np.where(has, part_idx[leaf.clip(0)], -1)
    return LabelledCloud(points[order].astype(np.float32), semantic.astype(np.int64), leaf.astype(np.int64),
                         part.astype(np.int64), transform, styles, roundness, covered[order])


def normalize_points(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Centre (bounding-box middle) and scale into the unit sphere, as the network expects.

    points: (N, 3) -> (normalised (N, 3) float32, centre (3,), scale) with
    ``normalised = (points - centre) / scale``.
    """
    points = np.asarray(points, dtype=np.float64)
    centre = (points.min(axis=0) + points.max(axis=0)) / 2
    scale = float(np.linalg.norm(points - centre, axis=1).max())
    scale = scale if scale > 0 else 1.0
    return ((points - centre) / scale).astype(np.float32), centre, scale
