"""Shared by the segmentation benchmarks on the test clouds of ``structedit evaluate --task segment``:
their command-line arguments and the nearest-true-surface oracle."""
from __future__ import annotations

import argparse

import numpy as np
from scipy.spatial import cKDTree

SURFACE_SAMPLES = 200_000  # noiseless samples of the true surfaces per cloud, for the oracle


def test_cloud_parser(description: str, limit: int, model: bool = True) -> argparse.ArgumentParser:
    """--data, --limit, --points, --seed (and --model, the segmenter weights) of a test-cloud benchmark."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--data", default="/work/data/synth")
    p.add_argument("--limit", type=int, default=limit)
    p.add_argument("--points", type=int, default=4096)
    if model:
        p.add_argument("--model", default=None)
    p.add_argument("--seed", type=int, default=0)
    return p


def nearest_surface_leaf(cloud, truth, rng: np.random.Generator, with_covered: bool = False) -> np.ndarray:
    """(N,) index into ``truth``'s leaves of the leaf whose true surface (its style and roundness,
    resampled noiseless, ``SURFACE_SAMPLES`` points; less the surface other parts cover unless
    ``with_covered``, as the cloud was sampled) is nearest to each point of ``cloud``."""
    from segmentation.clouds import COVER_TOLERANCE, sample_part_surfaces, uncovered

    boxes = np.stack([p.box for p in truth.leaves()])  # already in the cloud's frame
    surface, surface_leaf = sample_part_surfaces(boxes, cloud.styles, SURFACE_SAMPLES, rng, cloud.roundness)
    if not with_covered:
        seen = uncovered(surface, surface_leaf, boxes, cloud.styles, cloud.roundness,
                         COVER_TOLERANCE * cloud.transform.scale)
        surface, surface_leaf = surface[seen], surface_leaf[seen]
    return surface_leaf[cKDTree(surface).query(cloud.points)[1]]
