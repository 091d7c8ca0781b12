"""Stray points of a scan (outliers, flying pixels): found so that they can be left out before a
cloud is turned upright, normalised and segmented.

A few of them far out stretch the cloud's extent, so that the shape fills a small part of the unit
frame the networks see: 10 of them (0.25% of the points) made the examples' chair a refused
"table" whose top spans 70% of its height. A point is stray when its ``NEIGHBOURS``-th nearest
other point is farther than ``SPACINGS`` times the median of that distance over the cloud: a
surface sample's neighbours lie about one spacing away, a stray point's about the strays' spacing.
"""
from __future__ import annotations

import numpy as np

NEIGHBOURS = 4  # a point's neighbourhood: this many nearest other points
SPACINGS = 10  # ... farther than this many times the cloud's median such distance: a stray point


def stray_mask(points: np.ndarray) -> np.ndarray:
    """points (N, D) -> (N,) bool, True for the stray points (none of a cloud of at most
    ``NEIGHBOURS`` points). Repeated points do not count as neighbourhoods of size 0: the median is
    taken over the positive distances."""
    from scipy.spatial import cKDTree

    points = np.asarray(points, dtype=np.float64)
    if len(points) <= NEIGHBOURS:
        return np.zeros(len(points), dtype=bool)
    reach = cKDTree(points).query(points, NEIGHBOURS + 1)[0][:, NEIGHBOURS]
    positive = reach[reach > 0]
    if not len(positive):
        return np.zeros(len(points), dtype=bool)
    return reach > SPACINGS * float(np.median(positive))
