"""Large clouds: the segmenter sees a seeded subset of at most ``MAX_SEGMENT_POINTS`` points, and
every other point takes the labels of its nearest segmented point. The subset is taken in the points'
canonical order (``canonical_subset``), so the file's point order changes nothing, and of its distinct
points (``distinct_subset``), so a cloud written twice segments as the cloud.

The part rules after the network grow faster than linearly with the points (about 0.6 s at 20k
points, 2 s at 50k, 40 s and 3 GB at 200k on one CPU core); the network itself sees 2,048-4,096
points anyway. Of a fifth of the segmented points held out and labelled from the rest, the nearest
point's part was the segmenter's for 0.95-0.98 of them on real PartNet structures and furniture-
world clouds, the nearest box surface's (the rule before) for 0.43-0.76; on built sofa meshes the box
rule did better, 0.97 against 0.89 (3 clouds; ``benchmarks/large_clouds.py``).
"""
from __future__ import annotations

import numpy as np

MAX_SEGMENT_POINTS = 50_000


def seeded_subset(count: int, limit: int, seed: int) -> np.ndarray:
    """Sorted indices of the points of a cloud of ``count`` that are used (segmented, measured):
    all of them, or a seeded random ``limit`` of a larger cloud."""
    if count <= limit:
        return np.arange(count)
    return np.sort(np.random.default_rng(seed).choice(count, limit, replace=False))


def canonical_order(points: np.ndarray) -> np.ndarray:
    """(N,) indices that sort a cloud (N, 3) by x, then y, then z (stable for repeated points): the
    same points in the same order whatever order the file holds them in."""
    return np.lexsort(np.asarray(points).T[::-1])


def canonical_subset(points: np.ndarray, limit: int, seed: int) -> np.ndarray:
    """``seeded_subset`` of a cloud (N, 3) in its ``canonical_order``: (min(N, limit),) indices into
    ``points``, so that a segmentation does not change when the points are shuffled."""
    order = canonical_order(points)
    return order[seeded_subset(len(order), limit, seed)]


def distinct_subset(points: np.ndarray, limit: int, seed: int) -> np.ndarray:
    """``canonical_subset`` of a cloud's distinct points: (at most ``limit``,) indices into ``points``
    (N, 3), a point repeated counted once. A cloud written twice (or scans merged with their overlap)
    gives every point a twin at distance 0, which leaves the segmenter's neighbourhoods no shape; near
    twins (jittered copies) are not merged, since any distance would also merge points of a plain
    random sample. Without repeated points it is ``canonical_subset`` itself."""
    order = distinct_order(points)
    return order[seeded_subset(len(order), limit, seed)]


def distinct_order(points: np.ndarray) -> np.ndarray:
    """(D,) indices into ``points`` (N, 3) of its distinct points, the first of each point's copies,
    in canonical order (``canonical_order``)."""
    order = canonical_order(points)
    ranked = np.asarray(points)[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = (ranked[1:] != ranked[:-1]).any(axis=1)  # in canonical order the copies of a point are adjacent
    return order[first]


def spread_labels(points: np.ndarray, labelled: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Every point's labels: its own for the points of ``labelled`` (L,) indices, those of the
    nearest labelled point for the others. points (N, 3), labels (L, ...) -> (N, ...)."""
    from scipy.spatial import cKDTree

    out = np.empty((len(points),) + labels.shape[1:], dtype=labels.dtype)
    rest = np.ones(len(points), dtype=bool)
    rest[labelled] = False
    out[labelled] = labels
    if rest.any():
        out[rest] = labels[cKDTree(points[labelled]).query(points[rest])[1]]
    return out
