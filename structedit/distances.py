"""The paper's shape distances: geometric (Chamfer on leaf-box surfaces) and structural."""
from __future__ import annotations

import numpy as np
import torch

from .box import sample_box_surfaces
from .chamfer import chamfer
from .matching import match_children
from .shape import Part, Shape

GEO_POINTS = 2048


def shape_points(shape: Shape, n_points: int = GEO_POINTS, seed: int = 0) -> np.ndarray:
    """(n_points, 3) area-weighted points on the surfaces of the leaf boxes, deterministic per seed."""
    return sample_box_surfaces(shape.leaf_boxes(), n_points, seed)[0]


def geo_distance(a: Shape, b: Shape, n_points: int = GEO_POINTS, seed: int = 0) -> float:
    """Mean of the two directed mean nearest-neighbour distances (not squared) between
    ``n_points`` samples on the leaf boxes of each shape."""
    pa = torch.as_tensor(shape_points(a, n_points, seed), dtype=torch.float32)
    pb = torch.as_tensor(shape_points(b, n_points, seed + 1), dtype=torch.float32)
    with torch.no_grad():
        return float(chamfer(pa[None], pb[None])[0])


def unmatched_nodes(a: Part, b: Part) -> int:
    """Nodes of both subtrees left unmatched by the recursive label + box matching.

    Two leaves match fully; a leaf against an internal node leaves the internal node's
    descendants unmatched.
    """
    pairs = match_children(a, b)
    count = 0
    ma = {i for i, _ in pairs}
    mb = {j for _, j in pairs}
    count += sum(c.num_nodes() for i, c in enumerate(a.children) if i not in ma)
    count += sum(c.num_nodes() for j, c in enumerate(b.children) if j not in mb)
    return count + sum(unmatched_nodes(a.children[i], b.children[j]) for i, j in pairs)


def struct_distance(a: Shape, b: Shape) -> float:
    """Unmatched nodes of both trees divided by the number of nodes of ``a``."""
    if a.root.label != b.root.label:
        return float(a.num_nodes() + b.num_nodes()) / a.num_nodes()
    return unmatched_nodes(a.root, b.root) / a.num_nodes()
