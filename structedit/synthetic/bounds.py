"""Box corners and tight internal-node boxes.

An internal node's box is the axis-aligned (shape-frame) bounding box of its children's box
corners, computed bottom-up, so it encloses every descendant leaf exactly (rotated leaves such as
the X stretchers included). The synthetic shapes are upright, so axis-aligned boxes are tight.
"""
from __future__ import annotations

import itertools

import numpy as np

from ..quaternion import quat_rotate
from ..shape import Part

CORNER_SIGNS = np.array(list(itertools.product((-0.5, 0.5), repeat=3)))  # (8, 3)


def box_corners(boxes: np.ndarray) -> np.ndarray:
    """boxes: (M, 10) -> (M, 8, 3) corner points."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 10)
    local = CORNER_SIGNS[None] * boxes[:, None, 3:6]  # (M, 8, 3)
    return quat_rotate(boxes[:, None, 6:10], local) + boxes[:, None, :3]


def enclosing_box(points: np.ndarray) -> np.ndarray:
    """points: (P, 3) -> (10,) the axis-aligned box of the points (identity rotation)."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    return np.concatenate([(lo + hi) / 2, hi - lo, [1.0, 0.0, 0.0, 0.0]])


def fit_internal_boxes(root: Part) -> None:
    """Set every internal node's box (in place) to the tight box of its children's corners."""
    for child in root.children:
        if child.children:
            fit_internal_boxes(child)
    if root.children:
        corners = box_corners(np.stack([c.box for c in root.children]))
        root.box = enclosing_box(corners.reshape(-1, 3))
