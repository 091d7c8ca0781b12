"""The floor under a scanned piece of furniture: found so that it can be left out before segmentation.

Scans keep a patch of the floor the furniture stands on; segmented with it, the floor becomes a
seat or a tabletop as wide as the room and every edit drags it along. A floor here is the thin
horizontal slab of an upright cloud's points at its bottom (``SLAB`` of the height thick, at the
densest such level of the lowest ``LOW`` of the height, or, when that one is a floor, the highest
level over it with at least ``LAYER_SHARE`` of its points that is one too: a floor modelled as a
box is found by its top face, not its bottom) that reaches beyond the footprint of the points
above it (some of the slab's points lie
more than ``MARGIN`` of the footprint's size outside it, at least ``MIN_POINTS`` and ``MIN_SHARE``
of the cloud): a cabinet's bottom panel, a pedestal's disc or the feet of legs lie within the
footprint and are never a floor. A plane fitted to the slab's points beyond the footprint (a
floor a little tilted: an up axis a degree or two off) then makes the slab again; of it, the
points farther than twice its thickness from every point above it are the floor; the feet of
legs, next to the legs above them, stay. So would a ring of floor around each foot, a blob at the
bottom of every leg: the points next to the feet that lie in the floor's plane (within
``FLAT_SIGMAS`` of the noise of the floor found) and not under the shape (farther across than
``UNDER_SPACINGS`` of the floor's point spacing from every point just over the slab) are floor too
(``flat_floor``; the real PartNet chair on a floor disc: 1,100 floor points left -> 300, none of the
chair's taken; ``benchmarks/floor.py``). Two things a scan adds: stray points (outliers) over the
whole room, which would stretch the footprint over the floor, so the footprint is that of the
points above the slab that have near neighbours (``footprint``, ``strays.stray_mask``), and the
height is measured between quantiles (``STRAY_SHARE``), so that stray points far below do not
hide the floor's level; and points under the floor's plane (its edge, noise and strays below it)
are floor too: nothing stands under it.
"""
from __future__ import annotations

import numpy as np

SLAB = 0.02  # the floor's thickness, a share of the cloud's height
LOW = 0.1  # the floor's level is looked for in this lowest share of the height
MARGIN = 0.05  # floor points reach this share of the footprint's size beyond it
MIN_POINTS, MIN_SHARE = 50, 0.01  # ... at least this many of them, and this share of the cloud
FLAT_SIGMAS = 3  # a point within this many of the floor's noise sigmas of its plane lies in it (``flat_floor``)
UNDER_SPACINGS = 2  # ... and is under the shape within this many of the floor's point spacings, across, of a point over it
LAYER_SHARE = 0.25  # a level holding this share of the densest's points may be the floor's top (a slab has two faces)
STRAY_SHARE = 0.005  # the cloud's bottom and top: this quantile of the heights and its complement
FOOTPRINT_POINTS = 5000  # the footprint is judged on at most this many points over the slab (evenly drawn)


def floor_mask(points: np.ndarray) -> np.ndarray:
    """points (N, 3), upright (y up) -> (N,) bool, True for the points of a floor under the
    shape (none when the cloud has no floor)."""
    points = np.asarray(points, dtype=np.float64)
    none = np.zeros(len(points), dtype=bool)
    y = points[:, 1]
    if not len(points):
        return none
    bottom, top = np.quantile(y, [STRAY_SHARE, 1 - STRAY_SHARE])  # stray points below and above do not count
    height = float(top - bottom)
    if height <= 0:
        return none
    thick = SLAB * height
    bins = np.arange(bottom - thick, bottom + LOW * height + thick, thick)
    counts = np.histogram(y, bins)[0]
    densest = int(counts.argmax())
    beyond = _floor_level(points, bins[densest] + thick / 2, thick)
    if beyond is None:
        return none
    for k in np.flatnonzero(counts >= LAYER_SHARE * counts[densest])[::-1]:  # a floor's top face over its bottom
        higher = _floor_level(points, bins[k] + thick / 2, thick) if k > densest else None
        if higher is not None:
            beyond = higher
            break
    xz = points[:, [0, 2]]
    # the floor's plane, y = a x + b z + c, fitted to the slab's points beyond the footprint (floor alone)
    design = np.column_stack([xz[beyond], np.ones(int(beyond.sum()))])
    plane = np.linalg.lstsq(design, y[beyond], rcond=None)[0]
    rise = y - np.column_stack([xz, np.ones(len(points))]) @ plane  # (N,) height over the plane
    slab, above = np.abs(rise) <= thick, rise > thick
    from scipy.spatial import cKDTree

    out = none.copy()
    out[slab] = cKDTree(points[above]).query(points[slab])[0] > 2 * thick
    return out | (rise < -thick) | flat_floor(points, rise, out, thick)


def _floor_level(points: np.ndarray, level: float, thick: float) -> np.ndarray | None:
    """(N,) bool: the points of the slab at height ``level`` (``thick``) that lie beyond the
    footprint of the points above it, if they are enough to be a floor's; else None."""
    y, xz = points[:, 1], points[:, [0, 2]]
    slab, above = np.abs(y - level) <= thick, y > level + thick
    if above.sum() < MIN_POINTS:
        return None
    lo, hi = footprint(points[above][:, [0, 2]])
    pad = MARGIN * float((hi - lo).max())
    beyond = slab & ((xz < lo - pad) | (xz > hi + pad)).any(axis=1)
    return beyond if beyond.sum() >= max(MIN_POINTS, MIN_SHARE * len(points)) else None


def footprint(xz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The (lo, hi) corners (2,) of the x-z extent of the points ``xz`` (M, 2) over the floor, of an
    even draw of at most ``FOOTPRINT_POINTS`` of them, their stray ones (``strays.stray_mask``, in
    x-z) left out."""
    from .strays import stray_mask

    xz = xz[:: max(1, len(xz) // FOOTPRINT_POINTS)]
    xz = xz[~stray_mask(xz)]
    return xz.min(axis=0), xz.max(axis=0)


def flat_floor(points: np.ndarray, rise: np.ndarray, floor: np.ndarray, thick: float) -> np.ndarray:
    """The floor next to the feet: (N,) bool, the points not in ``floor`` (N,) bool, the floor found
    far from the shape, that lie within ``FLAT_SIGMAS`` of its noise (a robust sigma of its points'
    ``rise`` (N,) over the plane) of the plane and farther across (in x-z) than ``UNDER_SPACINGS`` of
    its point spacing from every point just over it (rise above that, up to 3 ``thick``: the lowest
    ends of legs and panels, under which their own feet lie). points (N, 3), upright."""
    from scipy.spatial import cKDTree

    flat_rise = rise[floor]
    sigma = 1.4826 * float(np.median(np.abs(flat_rise - np.median(flat_rise))))
    ground = points[floor][np.random.default_rng(0).permutation(int(floor.sum()))[:2000]]
    spacing = float(np.median(cKDTree(points[floor]).query(ground, 2)[0][:, 1]))
    flat = max(FLAT_SIGMAS * sigma, spacing / 2)
    near = ~floor & (np.abs(rise) <= flat)
    over = (rise > flat) & (rise <= 3 * thick)
    out = np.zeros(len(points), dtype=bool)
    if near.any() and over.any():
        across = cKDTree(points[over][:, [0, 2]]).query(points[near][:, [0, 2]])[0]
        out[np.flatnonzero(near)[across > UNDER_SPACINGS * spacing]] = True
    return out
