"""Shared by the edit benchmarks (contact.py, added_parts.py): real-like input clouds and the
floating-part count.

- scan-like synthetic clouds: test sources of the synthetic set (``--data``, the test split's
  distinct sources in ``structedit evaluate``'s seeded order), sampled by
  ``segmentation.clouds.make_cloud`` as the segmenter's test clouds are (box, rounded and
  cylinder parts, surface other parts cover left out, density gradient, missing regions, noise,
  outliers, a random yaw, scale and shift);
- the real PartNet chair scan ``structurenet_example/example_pc.pts`` (18,000 points, y up), read
  from the shared folder at run time, never copied.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

FLOAT_FACTOR = 2.5  # a part floats when none of its points is within this many input spacings of another part


def scan_like_clouds(data_dir: str, per_kind: int, points: int, seed: int = 0) -> list[tuple[str, np.ndarray]]:
    """[(name, (points, 3) float64)] for the first ``per_kind`` test sources of each kind."""
    from segmentation.clouds import CloudConfig, make_cloud
    from structedit.datasets import SynthDataset
    from structedit.evaluate import EvalSet

    data = SynthDataset(data_dir, "test")
    test = EvalSet.from_data(data, data.kinds, 1, seed)
    out = []
    for kind in test.kinds:
        for i, shape_id in enumerate(test.sources[kind][:per_kind]):
            cloud = make_cloud(data.load(kind, shape_id), np.random.default_rng([seed, i]), CloudConfig(n_points=points))
            out.append((f"{kind}/{shape_id}", cloud.points.astype(np.float64)))
    return out


def real_chair(shared: str) -> list[tuple[str, np.ndarray]]:
    """[("real/partnet_chair", (18000, 3))] or [] when the shared file is not there."""
    from segmentation.point_io import read_cloud

    path = Path(shared) / "data" / "real" / "structurenet_example" / "example_pc.pts"
    return [("real/partnet_chair", read_cloud(path).points.astype(np.float64))] if path.exists() else []


def floating_labels(points: np.ndarray, part: np.ndarray, spacing: float) -> set[int]:
    """The parts (``part`` values) of a labelled cloud with no point within ``FLOAT_FACTOR x
    spacing`` of a point of another part (none when the cloud has one part)."""
    from scipy.spatial import cKDTree

    labels = np.unique(part)
    if len(labels) < 2:
        return set()
    pairs = cKDTree(points).query_pairs(FLOAT_FACTOR * spacing, output_type="ndarray")
    across = part[pairs[:, 0]] != part[pairs[:, 1]]
    return set(labels.tolist()) - set(np.unique(part[pairs[across].ravel()]).tolist())


def floating_parts(points: np.ndarray, part: np.ndarray, spacing: float) -> tuple[int, int]:
    """(floating, parts): the number of ``floating_labels`` and of parts of a labelled cloud."""
    return len(floating_labels(points, part, spacing)), len(np.unique(part))


def input_point_paths(source, count: int) -> np.ndarray:
    """(count,) the label path of each input point's part in ``source`` (``EditPipeline.segment`` of
    a cloud of ``count`` points), "" for the points it left out (a floor, strays)."""
    paths = np.array([path for path, _ in source.shape.walk()], dtype=object)
    out = np.full(count, "", dtype=object)
    out[source.kept] = paths[source.point_part]
    return out
