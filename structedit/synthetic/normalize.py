"""Unit-sphere normalisation of a shape's leaves.

Choice: the centre is the centre of the axis-aligned bounding box of all leaf-box corners (exact
and independent of any sampling; the original used the mean of 200 random surface points), and
the scale puts the farthest leaf-box corner at radius 1. Box surfaces are convex, so their farthest
point is a corner: every point of every leaf box then lies in the unit ball, and some corner lies on
its sphere. Translation and uniform scaling keep rotations, so only centres and sizes change.
"""
from __future__ import annotations

import numpy as np

from ..shape import Part
from .bounds import box_corners


def unit_sphere_transform(leaf_boxes: np.ndarray) -> tuple[np.ndarray, float]:
    """leaf_boxes: (L, 10) -> (centre (3,), scale): ``x' = (x - centre) * scale``."""
    corners = box_corners(leaf_boxes).reshape(-1, 3)
    centre = (corners.min(axis=0) + corners.max(axis=0)) / 2
    radius = float(np.linalg.norm(corners - centre, axis=1).max())
    if radius <= 0:
        raise ValueError("cannot normalise a shape whose leaves have no extent")
    return centre, 1.0 / radius


def normalize_leaves(root: Part) -> None:
    """Move and scale the leaves of ``root`` (in place) into the unit sphere."""
    leaves = [p for _, p in root.walk() if p.is_leaf]
    centre, scale = unit_sphere_transform(np.stack([p.box for p in leaves]))
    for p in leaves:
        box = p.box.copy()
        box[:3] = (box[:3] - centre) * scale
        box[3:6] *= scale
        p.box = box
