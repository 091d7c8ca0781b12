"""The paper's shape distances: geometric (Chamfer on leaf-box surfaces) and structural.

``geo_distance`` samples each shape independently, as the original does (it samples every shape
with trimesh, unseeded): the 2048 points of a shape come from a seed derived from the shape
itself, a hash of its leaf boxes in a canonical order (the rows sorted), salted with ``seed``. So a
shape's points depend neither on the shape it is compared with, nor on the order of its
children, nor on where it sits in a list, and every distance is reproducible. Two different shapes
get independent samples, so an output that keeps some of the source's parts exactly does not see
their sampling noise cancel. A shape compared with an identical copy (the same leaf boxes) takes
a second, independent draw for the copy: the distance of a shape to itself is the sampling noise
floor (about 0.025 for the synthetic shapes at 2048 points; their nearest other variant is at
about 0.03), not 0, as with the original's independent samples. The distance is exactly
symmetric.

Nearest neighbours come from exact float64 k-d trees (scipy), which on a CPU is several times
faster than a dense 2048 x 2048 distance matrix. Samples and trees are cached per (leaf boxes,
n_points, seed, draw), so distances from one shape to many cost one sampling and one tree.
``geo_distance_matrix`` gives every pair of two lists the same distances with one k-d tree query
per shape instead of two per pair, the query points in their own tree's order (neighbouring
queries walk the same branches): about a quarter faster.

``struct_distance`` follows the original's ``struct_dist`` (reference §6): children are matched
recursively (same label, linear assignment on the box distance), a leaf against an internal node
leaves the internal node's descendants unmatched, and the count of unmatched nodes of both trees
is divided by the node count of ``a``. Roots with different labels match nothing. Parts whose
children are all leaves are counted by label without the assignment (the same count).
"""
from __future__ import annotations

import hashlib
from collections import Counter, OrderedDict
from typing import NamedTuple, Sequence

import numpy as np
from scipy.spatial import cKDTree

from .box import sample_box_surfaces
from .matching import match_children
from .shape import Part, Shape

GEO_POINTS = 2048
_CACHE_SIZE = 2048


class Sampled(NamedTuple):
    """One draw of a shape's surface points: points (n_points, 3) read-only, their k-d tree,
    ``key``, the canonical leaf boxes' identity (equal keys: the same leaf boxes), and ``ordered``,
    the points in the tree's order (nearby points next to each other: the faster order to query)."""

    points: np.ndarray
    tree: cKDTree
    key: bytes
    ordered: np.ndarray


_cache: OrderedDict[tuple, Sampled] = OrderedDict()


def canonical_leaf_boxes(shape: Shape) -> np.ndarray:
    """(L, 10) float64 leaf boxes in a canonical order (rows sorted), independent of child order."""
    boxes = np.ascontiguousarray(shape.leaf_boxes(), dtype=np.float64)
    return np.ascontiguousarray(boxes[np.lexsort(boxes.T[::-1])])


def sampled(shape: Shape, n_points: int = GEO_POINTS, seed: int = 0, draw: int = 0) -> Sampled:
    """The shape's points for (n_points, seed, draw) and their k-d tree, cached.

    The sampling seed hashes the canonical leaf boxes with (n_points, seed, draw); another ``draw``
    is another independent sample of the same shape.
    """
    boxes = canonical_leaf_boxes(shape)
    key = boxes.tobytes()
    cache_key = (key, n_points, seed, draw)
    hit = _cache.get(cache_key)
    if hit is not None:
        _cache.move_to_end(cache_key)
        return hit
    digest = hashlib.blake2b(key + np.array([n_points, seed, draw], dtype=np.int64).tobytes(), digest_size=8)
    points = sample_box_surfaces(boxes, n_points, int.from_bytes(digest.digest(), "little"))[0]
    points.flags.writeable = False
    tree = cKDTree(points)
    _cache[cache_key] = hit = Sampled(points, tree, key, points[tree.indices])
    if len(_cache) > _CACHE_SIZE:
        _cache.popitem(last=False)
    return hit


def sampled_pair(a: Shape, b: Shape, n_points: int = GEO_POINTS, seed: int = 0) -> tuple[Sampled, Sampled]:
    """The draws ``geo_distance(a, b)`` compares: each shape's own; draw 1 for ``b`` if it equals ``a``."""
    sa = sampled(a, n_points, seed)
    sb = sampled(b, n_points, seed)
    if sb.key == sa.key:
        sb = sampled(b, n_points, seed, draw=1)
    return sa, sb


def chamfer_of(sa: Sampled, sb: Sampled) -> float:
    """Mean of the two directed mean nearest-neighbour distances (not squared) of two draws."""
    return 0.5 * float(sb.tree.query(sa.ordered)[0].mean() + sa.tree.query(sb.ordered)[0].mean())


def geo_distance_matrix(refs: Sequence[Shape], outs: Sequence[Shape], n_points: int = GEO_POINTS,
                        seed: int = 0) -> np.ndarray:
    """(R, O) ``geo_distance(ref, out)`` of every ref against every out, from one query of each
    ref's tree with all outs' points and one of each out's tree with all refs' points."""
    ra = [sampled(r, n_points, seed) for r in refs]
    ob = [sampled(o, n_points, seed) for o in outs]
    if not ra or not ob:
        return np.zeros((len(ra), len(ob)))
    all_out, all_ref = np.concatenate([d.ordered for d in ob]), np.concatenate([d.ordered for d in ra])
    to_ref = np.stack([d.tree.query(all_out)[0].reshape(len(ob), -1).mean(1) for d in ra])  # (R, O)
    to_out = np.stack([d.tree.query(all_ref)[0].reshape(len(ra), -1).mean(1) for d in ob], axis=1)  # (R, O)
    matrix = 0.5 * (to_ref + to_out)
    for i, j in zip(*np.nonzero([[a.key == b.key for b in ob] for a in ra])):  # the same boxes: a second draw
        matrix[i, j] = geo_distance(refs[i], outs[j], n_points, seed)
    return matrix


def shape_points(shape: Shape, n_points: int = GEO_POINTS, seed: int = 0) -> np.ndarray:
    """(n_points, 3) area-weighted points on the surfaces of the leaf boxes, deterministic per
    (shape, seed) and independent of the order of the children.

    The array is shared with a cache and read-only; copy it before changing it.
    """
    return sampled(shape, n_points, seed).points


def geo_distance(a: Shape, b: Shape, n_points: int = GEO_POINTS, seed: int = 0) -> float:
    """Mean of the two directed mean nearest-neighbour distances (not squared) between
    ``n_points`` independent samples on the leaf boxes of each shape (see the module docstring)."""
    return chamfer_of(*sampled_pair(a, b, n_points, seed))


def unmatched_nodes(a: Part, b: Part) -> int:
    """Nodes of both subtrees left unmatched by the recursive label + box matching.

    Two leaves match fully; a leaf against an internal node leaves the internal node's
    descendants unmatched. When all children of both parts are leaves, any pairing within a label
    matches min(n_a, n_b) of them and leaves nothing below, so the count needs no assignment.
    """
    if all(not c.children for c in a.children) and all(not c.children for c in b.children):
        counts = Counter(c.label for c in a.children)
        counts.subtract(c.label for c in b.children)
        return sum(abs(v) for v in counts.values())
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
