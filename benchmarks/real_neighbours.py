"""The test shapes of a real-structure folder and each one's geo-nearest test shapes (N^g), ranked as
``structedit evaluate`` ranks them (256 points per shape, batched Chamfer)."""
from __future__ import annotations

from pathlib import Path


def held_out_neighbours(folder: str | Path, k: int, seed: int = 0):
    """A ``<cat>_hier`` folder -> (its test shapes, (S, k) indices of each one's k nearest)."""
    from structedit.datasets import StructureNetDataset
    from structedit.neighborhoods import knn_neighborhoods

    folder = Path(folder)
    shapes = StructureNetDataset(folder.parent, "test", categories=[folder.name.removesuffix("_hier")]).shapes()
    near = knn_neighborhoods(shapes, k, "geo", progress=False, n_points=256, seed=seed, backend="torch").indices
    return shapes, near
