"""Writing a furniture folder (what ``structedit synth --family furniture`` makes).

Layout of DIR, StructureNet's release format (what ``structedit.datasets.StructureNetDataset``
reads)::

    <cat>_hier/<id>.json       PartNet hierarchy JSON, ids 00000 ... in pre-order 0..P-1
    <cat>_hier/train.txt, test.txt   the split: ``TEST_FRACTION`` of the ids held out by SHA-256 of
                               "<seed>:<id>" (``shapeassembly.importer.held_out_ids``), the rest train
    <cat>_geo/<id>.npz         key ``parts``: (P, 1000, 3) float32, row i = points on node i's meshes

``<cat>`` is ``chair``, ``table`` and ``storagefurniture`` (category ``storage``). Each shape has its
own random stream ``(seed, category, index)``, so the shapes of a small set are the first shapes of
a larger one with the same seed and the worker count changes nothing. Files are written
atomically, the split lists last; the npz files carry fixed zip timestamps so that one seed gives
byte-identical folders.
"""
from __future__ import annotations

import io
import multiprocessing
import os
import sys
import zipfile
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ...atomic import atomic_path, atomic_write_text, staged_dir
from ...errors import InputError
from ...partnet_io import save_shape
from ...shape import Shape
from ...shapeassembly.importer import FOLDERS, held_out_ids
from ..writer import check_output, worker_count
from .assembly import Node, assemble, sample_points
from .chair import build_chair
from .meshes import Solid
from .storage import build_storage
from .table import build_table

CATEGORIES: dict[str, tuple[Callable[[np.random.Generator], Node], str]] = {
    "chair": (build_chair, "partnet_chair"),
    "table": (build_table, "partnet_table"),
    "storage": (build_storage, "partnet_storage"),
}
POINTS_PER_NODE = 1000
TEST_FRACTION = 0.15


def shape_id(index: int) -> str:
    return f"{index:05d}"


def geo_folder(category: str) -> str:
    """``chair_geo``, ``table_geo``, ``storagefurniture_geo``."""
    return FOLDERS[category][: -len("_hier")] + "_geo"


def build_solids(category: str, seed: int, index: int) -> tuple[Shape, list[list[Solid]]]:
    """Shape ``index`` of ``category`` in the set made with ``seed`` and, per node id, its leaves' solids."""
    build, taxonomy = CATEGORIES[category]
    stream = list(CATEGORIES).index(category)
    return assemble(build(np.random.default_rng([seed, stream, index])), taxonomy, shape_id(index))


def build_furniture(category: str, seed: int, index: int) -> tuple[Shape, np.ndarray]:
    """Shape ``index`` of ``category`` in the set made with ``seed`` and its points (P, 1000, 3) float32."""
    shape, solids = build_solids(category, seed, index)
    rng = np.random.default_rng([seed, list(CATEGORIES).index(category), index, 1])
    points = np.stack([sample_points(s, POINTS_PER_NODE, rng) for s in solids]).astype(np.float32)
    return shape, points


def save_points(path: str | os.PathLike, parts: np.ndarray) -> None:
    """Write ``{"parts": parts}`` as an .npz atomically, with a fixed timestamp (byte-reproducible)."""
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, np.ascontiguousarray(parts), allow_pickle=False)
    info = zipfile.ZipInfo("parts.npy", date_time=(1980, 1, 1, 0, 0, 0))
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_STORED) as archive:
        archive.writestr(info, buffer.getvalue())


def write_one(task: tuple[str, str, int, int]) -> int:
    """Write one shape's JSON and npz; task = (out dir, category, seed, index)."""
    out, category, seed, index = task
    shape, points = build_furniture(category, seed, index)
    save_shape(shape, Path(out) / FOLDERS[category] / f"{shape_id(index)}.json")
    save_points(Path(out) / geo_folder(category) / f"{shape_id(index)}.npz", points)
    return 1


def write_furniture(out: str | os.PathLike, sources: int, seed: int = 0, categories: Sequence[str] = tuple(CATEGORIES),
                    workers: int | None = None, overwrite: bool = False, progress: bool = True) -> dict[str, dict]:
    """Generate and write ``sources`` shapes per category; returns {category: {"train": ids, "test": ids}}."""
    from tqdm import tqdm

    if sources < 1:
        raise InputError(f"--sources must be at least 1, got {sources}")
    unknown = [c for c in categories if c not in CATEGORIES]
    if unknown or not categories:
        raise InputError(f"unknown category {unknown[0] if unknown else None!r}: use {', '.join(CATEGORIES)}")
    categories = list(dict.fromkeys(categories))
    workers = worker_count(workers)
    out = Path(out)
    check_output(out, overwrite)
    with staged_dir(out, keep_others=True) as stage:
        for category in categories:
            (stage / FOLDERS[category]).mkdir(exist_ok=True)
            (stage / geo_folder(category)).mkdir(exist_ok=True)
        tasks = [(str(stage), c, seed, i) for c in categories for i in range(sources)]
        with tqdm(total=len(tasks), unit="shape", file=sys.stderr, disable=not progress, desc="synth furniture") as bar:
            if workers == 1:
                for task in tasks:
                    bar.update(write_one(task))
            else:
                with multiprocessing.get_context().Pool(min(workers, len(tasks))) as pool:
                    for n in pool.imap_unordered(write_one, tasks, chunksize=4):
                        bar.update(n)
        splits = {}
        for category in categories:
            ids = [shape_id(i) for i in range(sources)]
            test = held_out_ids(ids, TEST_FRACTION, seed)
            splits[category] = {"train": [i for i in ids if i not in test], "test": [i for i in ids if i in test]}
            for name, chosen in splits[category].items():
                atomic_write_text(stage / FOLDERS[category] / f"{name}.txt", "".join(f"{i}\n" for i in chosen))
    return splits
