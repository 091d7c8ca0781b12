"""The paper's shape distances: geometric (Chamfer on leaf-box surfaces) and structural.

``geo_distance`` samples both shapes with the same seed (common random numbers): it is then
exactly symmetric and exactly 0 for two equal shapes, and its sampling noise largely cancels for
similar shapes. Nearest neighbours come from exact float64 k-d trees (scipy), which on a CPU is
several times faster than a dense 2048 x 2048 distance matrix. Samples and trees are cached per
(leaf boxes, n_points, seed), so distances from one shape to many cost one sampling.

``struct_distance`` follows the original's ``struct_dist`` (reference §6): children are matched
recursively (same label, linear assignment on the box distance), a leaf against an internal node
leaves the internal node's descendants unmatched, and the count of unmatched nodes of both trees
is divided by the node count of ``a``. Roots with different labels match nothing.
"""
from __future__ import annotations

from collections import OrderedDict

import numpy as np
from scipy.spatial import cKDTree

from .box import sample_box_surfaces
from .matching import match_children
from .shape import Part, Shape

GEO_POINTS = 2048
_CACHE_SIZE = 512
_cache: OrderedDict[tuple, tuple[np.ndarray, cKDTree]] = OrderedDict()


def _sampled(shape: Shape, n_points: int, seed: int) -> tuple[np.ndarray, cKDTree]:
    """(points (n_points, 3) read-only, k-d tree over them), cached by the leaf boxes' bytes."""
    boxes = np.ascontiguousarray(shape.leaf_boxes(), dtype=np.float64)
    key = (boxes.tobytes(), n_points, seed)
    hit = _cache.get(key)
    if hit is not None:
        _cache.move_to_end(key)
        return hit
    points = sample_box_surfaces(boxes, n_points, seed)[0]
    points.flags.writeable = False
    _cache[key] = hit = (points, cKDTree(points))
    if len(_cache) > _CACHE_SIZE:
        _cache.popitem(last=False)
    return hit


def shape_points(shape: Shape, n_points: int = GEO_POINTS, seed: int = 0) -> np.ndarray:
    """(n_points, 3) area-weighted points on the surfaces of the leaf boxes, deterministic per seed.

    The array is shared with a cache and read-only; copy it before changing it.
    """
    return _sampled(shape, n_points, seed)[0]


def geo_distance(a: Shape, b: Shape, n_points: int = GEO_POINTS, seed: int = 0) -> float:
    """Mean of the two directed mean nearest-neighbour distances (not squared) between
    ``n_points`` samples on the leaf boxes of each shape (both sampled with ``seed``)."""
    pa, ta = _sampled(a, n_points, seed)
    pb, tb = _sampled(b, n_points, seed)
    return 0.5 * float(tb.query(pa)[0].mean() + ta.query(pb)[0].mean())


def unmatched_nodes(a: Part, b: Part) -> int:
    """Nodes of both subtrees left unmatched by the recursive label + box matching.

    Two leaves match fully; a leaf against an internal node leaves the internal node's
    descendants unmatched.
    """
    pairs = match_children(a, b)
    ma = {i for i, _ in pairs}
    mb = {j for _, j in pairs}
    count = sum(c.num_nodes() for i, c in enumerate(a.children) if i not in ma)
    count += sum(c.num_nodes() for j, c in enumerate(b.children) if j not in mb)
    return count + sum(unmatched_nodes(a.children[i], b.children[j]) for i, j in pairs)


def struct_distance(a: Shape, b: Shape) -> float:
    """Unmatched nodes of both trees divided by the number of nodes of ``a``."""
    if a.root.label != b.root.label:
        return float(a.num_nodes() + b.num_nodes()) / a.num_nodes()
    return unmatched_nodes(a.root, b.root) / a.num_nodes()
