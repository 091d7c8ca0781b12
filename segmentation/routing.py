"""Which bundled segmenter reads a cloud or a dataset: the chair segmenter or the furniture segmenter.

- A cloud (``segment_routed``): the furniture segmenter tells its category (``classify``); a table
  or a cabinet is segmented by it, in PartNet's vocabulary; a chair is segmented again by the chair
  segmenter (the chair editor's vocabulary), at the turn the furniture segmenter found (it finds the
  front of more real chairs than the chair segmenter's own search: ``benchmarks/chair_yaw.py``), and
  so is a cloud taken for a table that stands taller than any table (``TALLEST_TABLE``: a floor lamp), with
  a search of its own. ``EditPipeline`` and ``structedit segment --segmenter auto`` both go this way.
- A dataset (``segmenter_for_taxonomies``): the bundled segmenter whose label space knows the
  taxonomies of its shapes (``structedit evaluate --task segment --segmenter auto``).
"""
from __future__ import annotations

from typing import Any, Iterable

import numpy as np

from structedit.errors import InputError

from .recogniser import TALLEST_TABLE, height_over_width

WEIGHTS = {"chair": "segmenter", "furniture": "furniture_segmenter"}  # ``segment_routed``'s paths -> bundled names
BUNDLED = tuple(WEIGHTS.values())  # the chair segmenter, then the furniture segmenter
AUTO = "auto"  # the CLIs' name for "pick one of BUNDLED" (and for "find the category")
CATEGORIES = ("chair", "table", "storage_furniture")  # the root labels the bundled segmenters know
CATEGORY_NAMES = {"storage": "storage_furniture", "cabinet": "storage_furniture"}  # other words for a root label


def segment_routed(points: np.ndarray, chair: Any, furniture: Any = None, category: str | None = None,
                   seed: int = 0) -> tuple[Any, str]:
    """Upright points (N, 3) -> (segmentation result, "chair" or "furniture": the segmenter that made
    it). ``chair``, ``furniture``: ``PartSegmenter``-like (``furniture`` None: the chair segmenter
    alone); ``category`` (a root label) skips the classification."""
    yaw = None
    if furniture is not None and category != "chair":
        if category is None:
            category, yaw = furniture.classify(points, seed)
            if category == "table" and height_over_width(points) > TALLEST_TABLE:
                category, yaw = "chair", None  # taller than any table: the chair path's recogniser judges it
        if category != "chair":
            return furniture.segment(points, seed=seed, yaw=yaw, category=category), "furniture"
    elif category not in (None, "chair"):
        raise InputError(f"a {category.replace('_', ' ')} needs the furniture segmenter, which is not loaded")
    return chair.segment(points, seed=seed, yaw=yaw), "chair"


def segmenter_for_taxonomies(names: Iterable[str]):
    """(name, loaded ``PartSegmenter``) of the first of ``BUNDLED`` whose label space holds every
    taxonomy of ``names``; InputError if none."""
    from .segmenter import PartSegmenter

    wanted = set(names)
    for bundled in BUNDLED:
        segmenter = PartSegmenter.from_pretrained(bundled)
        if wanted <= {t.name for t in segmenter.label_space.taxonomies}:
            return bundled, segmenter
    raise InputError(f"no bundled segmenter knows the taxonomies {', '.join(sorted(wanted))}: "
                     "name one with --segmenter")
