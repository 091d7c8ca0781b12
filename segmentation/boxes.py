"""Tight oriented boxes of point sets, centred at the middle of the extents (not the point mean).

Two fitters:

- ``fit_obb(points, upright=False)``: PCA axes (by decreasing variance, made right-handed), the
  extents of the points along them, the centre at the middle of those extents mapped back.
- ``fit_obb(points, upright=True)`` (the default for segmentation, since the synthetic family and
  PartNet are upright, y up): the box keeps y as one axis and turns only about it. Its yaw is the
  best of the PCA axis of the x-z coordinates and the edge directions of their convex hull: the one
  with the smallest footprint area (the minimum-area rectangle contains a hull edge, so on clean
  data this is the tight footprint; PCA alone is ambiguous for square footprints). The yaw is folded
  into (-45, 45] degrees, so a box aligned with the world axes gets the identity rotation, as the
  synthetic shapes' boxes have.

Either box contains every input point; the result is a 10-d box (centre, size, quaternion).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from structedit.quaternion import matrix_to_quat


def fit_obb(points: np.ndarray, upright: bool = True) -> np.ndarray:
    """points: (P, 3), P >= 1 -> (10,) box enclosing all points."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(points) == 0:
        raise ValueError("cannot fit a box to no points")
    axes = _upright_axes(points) if upright else _pca_axes(points)  # (3, 3), columns = box axes
    local = points @ axes  # (P, 3)
    lo, hi = local.min(axis=0), local.max(axis=0)
    centre = axes @ ((lo + hi) / 2)
    return np.concatenate([centre, hi - lo, matrix_to_quat(axes)])


def _pca_axes(points: np.ndarray) -> np.ndarray:
    """Principal axes by decreasing variance, right-handed. -> (3, 3) columns."""
    centred = points - points.mean(axis=0)
    _, vecs = np.linalg.eigh(centred.T @ centred)
    axes = vecs[:, ::-1].copy()
    axes[:, 2] = np.cross(axes[:, 0], axes[:, 1])
    return axes


def _upright_axes(points: np.ndarray) -> np.ndarray:
    """Box axes (x', y, z') turned about y by the yaw of the smallest x-z footprint. -> (3, 3)."""
    xz = points[:, [0, 2]]
    candidates = [_pca_yaw(xz)]
    if len(xz) >= 3:
        try:
            hull = xz[ConvexHull(xz).vertices]
            edges = np.roll(hull, -1, axis=0) - hull
            candidates.extend(np.arctan2(edges[:, 1], edges[:, 0]))
            xz = hull
        except QhullError:  # collinear or coincident points: PCA's yaw is exact
            pass
    yaws = np.asarray(candidates)
    c, s = np.cos(yaws), np.sin(yaws)
    u = xz[:, :1] * c + xz[:, 1:] * s  # (P, Y) coordinates along each candidate x' = (c, 0, s)
    w = -xz[:, :1] * s + xz[:, 1:] * c  # along z' = (-s, 0, c)
    area = (u.max(0) - u.min(0)) * (w.max(0) - w.min(0))
    best = int(np.argmin(area - 1e-12 * (np.arange(len(yaws)) == 0)))  # ties go to PCA
    yaw = (yaws[best] + np.pi / 4) % (np.pi / 2) - np.pi / 4  # fold: a quarter turn swaps x', z'
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def _pca_yaw(xz: np.ndarray) -> float:
    centred = xz - xz.mean(axis=0)
    _, vecs = np.linalg.eigh(centred.T @ centred)
    major = vecs[:, -1]
    return float(np.arctan2(major[1], major[0]))
