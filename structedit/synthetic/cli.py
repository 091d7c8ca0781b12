"""``structedit synth``: write a synthetic dataset.

``--family synshapes`` (default): the paper's chair/sofa/stool set with its edit-transfer tuples
(``writer``); ``--family furniture``: chairs, tables and storage furniture with part meshes, as a
StructureNet folder (``furniture.writer``). ``--kinds`` and ``--tuples`` are synshapes options,
``--categories`` a furniture one.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from typing import Sequence

from ..cli_util import make_parser, seed_value
from ..errors import InputError
from .transfer import TUPLES_PER_COLUMN
from .variants import KINDS, NUM_VARIANTS

FAMILIES = ("synshapes", "furniture")
FURNITURE_CATEGORIES = ("chair", "table", "storage")  # the keys of furniture.writer.CATEGORIES


def build_parser() -> argparse.ArgumentParser:
    parser = make_parser("structedit synth", "Write a synthetic dataset: the chair/sofa/stool set (synshapes) or "
                                             "chairs, tables and storage with part meshes (furniture).")
    parser.add_argument("--family", choices=FAMILIES, default="synshapes",
                        help="synshapes: the paper's chair/sofa/stool set; furniture: a StructureNet folder of "
                             "chairs, tables and storage furniture with per-part points")
    parser.add_argument("--out", required=True, help="output folder (new or empty, unless --overwrite)")
    parser.add_argument("--sources", type=int, default=200,
                        help="synshapes: source shapes per kind (96 variants each); furniture: shapes per category")
    parser.add_argument("--seed", type=seed_value, default=0, help="seed of the shapes, the split and the transfer tuples")
    parser.add_argument("--kinds", nargs="+", choices=KINDS, default=list(KINDS), help="synshapes kinds to generate")
    parser.add_argument("--categories", nargs="+", choices=FURNITURE_CATEGORIES, default=list(FURNITURE_CATEGORIES),
                        help="furniture categories to generate")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="worker processes (default: the CPU count)")
    parser.add_argument("--tuples", type=int, default=TUPLES_PER_COLUMN,
                        help="edit-transfer tuples per column (from the test sources)")
    parser.add_argument("--overwrite", action="store_true",
                        help="write into a non-empty folder (the entries the set writes replace those of the same names)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


FAMILY_OPTIONS = {"synshapes": ("kinds", "tuples"), "furniture": ("categories",)}  # options of one family only


def main(argv: Sequence[str]) -> int:
    from ..cli_util import given_options

    parser = build_parser()
    args = parser.parse_args(list(argv))
    given = given_options(parser, argv)
    for family, names in FAMILY_OPTIONS.items():
        for name in (n for n in names if n in given and family != args.family):
            warnings.warn(f"--{name} is an option of --family {family}; ignored")
    if args.family == "furniture":
        return _furniture(args)
    if args.tuples < 0:
        raise InputError(f"--tuples must be at least 0, got {args.tuples}")
    from .writer import write_dataset

    start = time.perf_counter()
    index = write_dataset(args.out, args.sources, args.seed, args.kinds, args.workers, args.tuples,
                          args.overwrite, progress=not args.quiet)
    shapes = len(index["kinds"]) * args.sources * NUM_VARIANTS
    _warn_small_splits(index["train_sources"], args.sources - index["train_sources"], args.tuples)
    print(f"wrote {shapes} shapes ({', '.join(index['kinds'])}; {index['train_sources']} train / "
          f"{args.sources - index['train_sources']} test sources) to {args.out} "
          f"in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return 0


def _warn_small_splits(train: int, test: int, tuples: int) -> None:
    """Say so when a split is empty or too small for the edit-transfer tuples (two test sources)."""
    if train == 0:
        warnings.warn(f"the train split is empty: {train + test} source(s) give {test} test and no train source "
                      f"(the first 3/4 of the sources train); use --sources 2 or more")
    if tuples > 0 and test < 2:
        warnings.warn(f"no edit-transfer tuples written: they take two test sources, and {test} of the "
                      f"{train + test} source(s) are test sources (the last 1/4); use --sources 5 or more")


def _furniture(args: argparse.Namespace) -> int:
    from .furniture import write_furniture

    start = time.perf_counter()
    splits = write_furniture(args.out, args.sources, args.seed, args.categories, args.workers, args.overwrite,
                             progress=not args.quiet)
    counts = ", ".join(f"{c} {len(s['train'])} train / {len(s['test'])} test" for c, s in splits.items())
    print(f"wrote {args.sources * len(splits)} furniture shapes ({counts}) to {args.out} "
          f"in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return 0
