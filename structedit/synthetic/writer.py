"""Writing a synthetic dataset folder (what ``structedit synth`` makes).

Layout of DIR::

    index.json                 seed, counts, per kind: params per source and, for every id, its
                               source, variant, the 4 sub-indices and the first identical variant's id
    <kind>/<id>.json           PartNet hierarchy JSON, id = f"{source*96 + variant:05d}"
    <kind>/train.txt, test.txt ids one per line: the first 3/4 of the sources (rounded down) train,
                               the rest test (the original's 150/50 of 200)
    transfer/<column>.txt      edit-transfer tuples "A B C D" (``transfer``), from test sources only;
                               column "chair->sofa" is the file chair_to_sofa.txt

Every variant is written, identical ones too (sofas have 24 distinct shapes per source, stools 8).
Files are written atomically; index.json is written last, so its presence marks a complete set.
Sources are spread over a process pool, one (kind, source) block of 96 shapes per task.
"""
from __future__ import annotations

import json
import multiprocessing
import os
import sys
from pathlib import Path
from typing import Sequence

from ..atomic import atomic_write_text, staged_dir
from ..errors import InputError
from ..partnet_io import save_shape
from .grammar import build_shape
from .params import source_params
from .transfer import COLUMNS, TUPLES_PER_COLUMN, column_filename, column_kinds, sample_tuples
from .variants import COMPONENTS, KINDS, NUM_VARIANTS, check_kind, decode_variant, first_identical_variant, \
    num_distinct_variants

INDEX_FORMAT = "structedit-synth/1"
TRANSFER_DIR = "transfer"


def shape_id(source: int, variant: int) -> str:
    """The file id of a variant of a source: f"{source*96 + variant:05d}"."""
    return f"{source * NUM_VARIANTS + variant:05d}"


def num_train_sources(sources: int) -> int:
    """The first ``3*sources//4`` sources are the training split, the rest the test split."""
    return 3 * sources // 4


def write_block(task: tuple[str, str, int, int]) -> int:
    """Write the 96 variants of one (kind, source); task = (out dir, kind, seed, source)."""
    out, kind, seed, source = task
    params = source_params(seed, kind, source)
    folder = Path(out) / kind
    for v in range(NUM_VARIANTS):
        save_shape(build_shape(kind, params, v), folder / f"{shape_id(source, v)}.json")
    return NUM_VARIANTS


def build_index(seed: int, sources: int, kinds: Sequence[str], columns: Sequence[str],
                tuples_per_column: int) -> dict:
    """The index.json content (see the module docstring)."""
    per_kind = {}
    for kind in kinds:
        shapes = {}
        for s in range(sources):
            for v in range(NUM_VARIANTS):
                shapes[shape_id(s, v)] = {"source": s, "variant": v, **decode_variant(v),
                                          "first_identical": shape_id(s, first_identical_variant(kind, v))}
        per_kind[kind] = {
            "distinct_variants": num_distinct_variants(kind),
            "params": [source_params(seed, kind, s).to_dict() for s in range(sources)],
            "shapes": shapes,
        }
    return {
        "format": INDEX_FORMAT,
        "seed": seed,
        "sources": sources,
        "train_sources": num_train_sources(sources),
        "variants_per_source": NUM_VARIANTS,
        "variant_index": "variant = " + " + ".join(f"{c}*{s}" for c, s in zip(COMPONENTS, (24, 12, 3, 1))),
        "kinds": list(kinds),
        "transfer": {c: f"{TRANSFER_DIR}/{column_filename(c)}" for c in columns},
        "tuples_per_column": tuples_per_column,
        "data": per_kind,
    }


def worker_count(workers: int | None) -> int:
    """The worker processes of a writer: ``workers``, or the CPU count for None; InputError below 1."""
    workers = (os.cpu_count() or 1) if workers is None else workers
    if workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    return workers


def check_output(out: Path, overwrite: bool) -> None:
    """Refuse a file, or a non-empty folder unless ``overwrite``: the set is then written into it
    through ``structedit.atomic.staged_dir(out, keep_others=True)``, so that a stopped or killed run
    leaves no partial set there, and the entries the set writes replace those of the same names
    (its other files stay)."""
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"{out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not overwrite:
        raise InputError(f"{out} is not empty; choose a new folder or pass --overwrite")


def write_dataset(out: str | os.PathLike, sources: int, seed: int = 0, kinds: Sequence[str] = KINDS,
                  workers: int | None = None, tuples_per_column: int = TUPLES_PER_COLUMN,
                  overwrite: bool = False, progress: bool = True) -> dict:
    """Generate and write the dataset; returns the index. ``workers``: processes (default all CPUs)."""
    from tqdm import tqdm

    if sources < 1:
        raise InputError(f"--sources must be at least 1, got {sources}")
    kinds = list(dict.fromkeys(check_kind(k) for k in kinds))
    if not kinds:
        raise InputError("no kinds to generate")
    workers = worker_count(workers)
    out = Path(out)
    check_output(out, overwrite)
    with staged_dir(out, keep_others=True) as stage:
        for kind in kinds:
            (stage / kind).mkdir(exist_ok=True)

        tasks = [(str(stage), kind, seed, s) for kind in kinds for s in range(sources)]
        with tqdm(total=len(tasks) * NUM_VARIANTS, unit="shape", file=sys.stderr, disable=not progress,
                  desc="synth") as bar:
            if workers == 1:
                for task in tasks:
                    bar.update(write_block(task))
            else:
                with multiprocessing.get_context().Pool(min(workers, len(tasks))) as pool:
                    for n in pool.imap_unordered(write_block, tasks):
                        bar.update(n)

        n_train = num_train_sources(sources)
        for kind in kinds:
            for split, block in (("train", range(n_train)), ("test", range(n_train, sources))):
                atomic_write_text(stage / kind / f"{split}.txt",
                                  "".join(f"{shape_id(s, v)}\n" for s in block for v in range(NUM_VARIANTS)))
        columns = [c for c in COLUMNS if all(k in kinds for k in column_kinds(c))]
        (stage / TRANSFER_DIR).mkdir(exist_ok=True)
        test_sources = range(n_train, sources)
        for column in columns:
            tuples = sample_tuples(column, test_sources, seed, tuples_per_column)
            atomic_write_text(stage / TRANSFER_DIR / column_filename(column),
                              "".join(" ".join(f"{i:05d}" for i in t) + "\n" for t in tuples))
        index = build_index(seed, sources, kinds, columns, tuples_per_column)
        atomic_write_text(stage / "index.json", json.dumps(index, separators=(",", ":")))
    return index
