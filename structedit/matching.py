"""Matching the children of two parts: same label only, linear assignment on box distance."""
from __future__ import annotations

import numpy as np
from scipy.spatial.distance import cdist

from .box import box_points
from .shape import Part


def box_cost(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise ``box_distance`` in float64. a: (N, 10), b: (M, 10) -> (N, M).

    The same numbers as ``chamfer.box_distance_matrix``, computed with numpy and scipy (exact,
    single-threaded): torch's per-op overhead and thread pool cost far more on these tiny problems.
    """
    pa, wa = box_points(np.asarray(a, dtype=np.float64))
    pb, wb = box_points(np.asarray(b, dtype=np.float64))
    n, m, k = len(pa), len(pb), pa.shape[1]
    d2 = cdist(pa.reshape(-1, 3), pb.reshape(-1, 3), "sqeuclidean").reshape(n, k, m, k)
    return 0.5 * ((d2.min(axis=3) * wa[:, :, None]).sum(1) + (d2.min(axis=1) * wb[None]).sum(2))


def match_children(a: Part, b: Part) -> list[tuple[int, int]]:
    """Index pairs (i into a.children, j into b.children) matched within each shared label.

    Each label group is solved by a linear assignment on ``box_cost``; a group of unequal sizes
    gives min(n_a, n_b) pairs. Children left out are unmatched.
    """
    from scipy.optimize import linear_sum_assignment

    groups: dict[str, tuple[list[int], list[int]]] = {}
    for i, c in enumerate(a.children):
        groups.setdefault(c.label, ([], []))[0].append(i)
    for j, c in enumerate(b.children):
        groups.setdefault(c.label, ([], []))[1].append(j)
    pairs = []
    for ia, jb in groups.values():
        if not ia or not jb:
            continue
        if len(ia) == 1 and len(jb) == 1:
            pairs.append((ia[0], jb[0]))
            continue
        cost = box_cost(np.stack([a.children[i].box for i in ia]), np.stack([b.children[j].box for j in jb]))
        rows, cols = linear_sum_assignment(cost)
        pairs.extend((ia[r], jb[c]) for r, c in zip(rows, cols))
    return sorted(pairs)
