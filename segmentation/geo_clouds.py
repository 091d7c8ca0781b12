"""Labelled clouds from StructureNet's per-part point sets instead of part boxes.

StructureNet's release (and ``structedit synth --family furniture``) stores beside each
``<cat>_hier/<id>.json`` a ``<cat>_geo/<id>.npz`` whose key ``parts`` holds one point set per node
id, (P, 1000, 3), sampled on that part's real surface in the frame of the boxes. A cloud here is made
of the leaves' sets: each of ``n_points`` points picks a leaf with a chance proportional to its
box's surface area (the sets have 1,000 points per part whatever its size; with ``part_balance``
the chance that every leaf gets the same expected count instead) and a point of its set, then gets
the randomisation of ``clouds.make_cloud`` that does not need the surface: Gaussian noise (which
also separates points drawn twice), outliers, the random yaw, scale and shift. Labels as
``make_cloud``'s: ``leaf`` indexes ``shape.leaves()``, ``part`` ``shape.parts()``.
"""
from __future__ import annotations

import math
import zipfile
from pathlib import Path

import numpy as np

from structedit.errors import InputError
from structedit.shape import Shape

from .clouds import CloudConfig, CloudTransform, LabelledCloud, leaf_labels


def geo_path(hier_file: Path) -> Path:
    """``.../<cat>_hier/<id>.json`` -> ``.../<cat>_geo/<id>.npz``."""
    folder = hier_file.parent
    return folder.parent / f"{folder.name.removesuffix('_hier')}_geo" / f"{hier_file.stem}.npz"


def read_part_points(path: Path, shape: Shape) -> np.ndarray:
    """The (P, M, 3) point sets of a ``<cat>_geo`` file, checked against the shape's node ids."""
    try:
        with np.load(path, allow_pickle=False) as data:
            parts = np.asarray(data["parts"], dtype=np.float64)
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as e:
        raise InputError(f"{path}: not a StructureNet point file with key 'parts' ({type(e).__name__})") from None
    ids = [p.id for p in shape.parts()]
    if parts.ndim != 3 or parts.shape[2] != 3 or max(ids) >= len(parts) or not np.isfinite(parts).all():
        raise InputError(f"{path}: 'parts' must be finite (P, M, 3) point sets for node ids up to {max(ids)}, "
                         f"got shape {parts.shape}")
    return parts


def geo_cloud(shape: Shape, parts: np.ndarray, rng: np.random.Generator, cfg: CloudConfig) -> LabelledCloud:
    """A randomised labelled cloud of ``cfg.n_points`` from the leaves' point sets ``parts`` (P, M, 3)."""
    leaves = shape.leaves()
    sizes = np.stack([p.box[3:6] for p in leaves])
    area = 2 * (sizes[:, 0] * sizes[:, 1] + sizes[:, 1] * sizes[:, 2] + sizes[:, 0] * sizes[:, 2]) + 1e-9
    weight = np.ones(len(leaves)) if cfg.part_balance > 0 and rng.random() < cfg.part_balance else area
    leaf = rng.choice(len(leaves), size=cfg.n_points, p=weight / weight.sum())
    sets = parts[[p.id for p in leaves]]  # (L, M, 3)
    return randomised_cloud(shape, sets[leaf, rng.integers(sets.shape[1], size=len(leaf))], leaf, rng, cfg)


def randomised_cloud(shape: Shape, points: np.ndarray, leaf: np.ndarray, rng: np.random.Generator,
                     cfg: CloudConfig) -> LabelledCloud:
    """Labelled points (N, 3) on the surface of ``shape``'s leaves (leaf (N,): index into
    ``shape.leaves()``, -1 none) -> the randomised cloud: noise, outliers (``cfg.outlier_max_fraction``
    of the points replaced), yaw, scale and shift as ``make_cloud``'s."""
    _, cls, part_idx = leaf_labels(shape)
    n_out = int(round(len(points) * rng.uniform(0, cfg.outlier_max_fraction)))
    keep = rng.permutation(len(points))[:len(points) - n_out]
    points, leaf = points[keep], leaf[keep]
    points = points + rng.normal(size=points.shape) * rng.uniform(0, cfg.noise_max)
    lo, hi = points.min(axis=0), points.max(axis=0)
    pad = 0.05 * (hi - lo)
    points = np.concatenate([points, rng.uniform(lo - pad, hi + pad, size=(n_out, 3))])
    leaf = np.concatenate([leaf, np.full(n_out, -1)])
    lo_s, hi_s = cfg.scale_range
    transform = CloudTransform(
        yaw=float(rng.uniform(-cfg.yaw_max, cfg.yaw_max)),
        scale=float(math.exp(rng.uniform(math.log(lo_s), math.log(hi_s)))),
        translation=tuple(float(t) for t in rng.uniform(-cfg.shift_max, cfg.shift_max, 3)))
    order = rng.permutation(len(points))
    points, leaf = transform.apply(points)[order], leaf[order]
    has = leaf >= 0
    n_leaves = len(cls)
    return LabelledCloud(points.astype(np.float32), np.where(has, cls[leaf.clip(0)], 0).astype(np.int64),
                         leaf.astype(np.int64), np.where(has, part_idx[leaf.clip(0)], -1).astype(np.int64),
                         transform, np.zeros(n_leaves, dtype=np.int64), np.zeros(n_leaves), np.zeros(len(points), dtype=bool))


SOURCES = ("boxes", "geo", "auto")  # where clouds are sampled: part boxes, <cat>_geo, or <cat>_geo where a shape has one


def dataset_cloud(dataset, kind: str, shape_id: str, rng: np.random.Generator, cfg: CloudConfig,
                  source: str = "boxes") -> tuple[Shape, LabelledCloud]:
    """(the shape, its randomised labelled cloud) of a dataset entry: ``make_cloud`` on its part boxes,
    or ``geo_cloud`` on its ``<cat>_geo`` point sets (``source``; a StructureNet folder only), or
    ``"auto"``: the point sets where the shape has a file, its boxes otherwise (a folder that mixes
    box-only structures with shapes that have part points, or a ``structedit synth`` folder); a
    PartNet ``ins_seg_h5`` dataset (``partnet_h5``) always gives its own points, ``cfg.n_points`` of them."""
    from .clouds import make_cloud

    shape = dataset.load(kind, shape_id)
    if hasattr(dataset, "labelled_points"):  # PartNet's ins_seg_h5: the scan's own points
        points, leaf = dataset.labelled_points(kind, shape_id)
        take = rng.choice(len(points), size=cfg.n_points, replace=len(points) < cfg.n_points)
        return shape, randomised_cloud(shape, points[take], leaf[take], rng, cfg)
    structurenet = hasattr(dataset, "path") and hasattr(dataset, "parts")
    if source == "boxes" or (source == "auto" and not structurenet):  # a synth folder has no point sets
        return shape, make_cloud(shape, rng, cfg)
    if not structurenet:
        raise InputError("points from <cat>_geo need a StructureNet folder")
    path = geo_path(dataset.path(kind, shape_id))
    if source == "auto" and not path.is_file():
        return shape, make_cloud(shape, rng, cfg)
    if not path.is_file():
        raise InputError(f"{path}: no point file for {dataset.path(kind, shape_id).name} (StructureNet's <cat>_geo)")
    return shape, geo_cloud(shape, read_part_points(path, shape), rng, cfg)
