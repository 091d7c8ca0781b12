"""``structedit import-shapeassembly``: ShapeAssembly programs -> a StructureNet folder (see ``importer``)."""
from __future__ import annotations

import argparse
import sys
import time
from typing import Sequence

from ..cli_util import make_parser, seed_value
from ..errors import InputError
from .importer import FOLDERS, SPLITS, TAXONOMIES


def build_parser() -> argparse.ArgumentParser:
    parser = make_parser(
        "structedit import-shapeassembly",
        "Execute ShapeAssembly programs, label their cuboids with PartNet's hierarchy and write "
                    "a StructureNet folder (<cat>_hier/<id>.json + train.txt/test.txt), unit sphere, y up.")
    parser.add_argument("src", help="a folder of <id>.txt programs, or one program file")
    parser.add_argument("--category", required=True, choices=list(FOLDERS), help="the programs' category")
    parser.add_argument("--out", required=True, help="output folder (gets <cat>_hier/)")
    parser.add_argument("--split", default="all", choices=SPLITS,
                        help="import only this split of our own train/test split (default: both)")
    parser.add_argument("--test-fraction", type=float, default=0.15, help="share of the ids held out as test")
    parser.add_argument("--seed", type=seed_value, default=0, help="seed of the train/test split")
    parser.add_argument("--taxonomy", default="partnet", choices=TAXONOMIES,
                        help="partnet (default): the category's PartNet labels; synthetic (chairs): the "
                             "segmenter's coarser vocabulary, for the pipeline's models")
    parser.add_argument("--quiet", action="store_true", help="no progress bar, no failure lines")
    return parser


def main(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(list(argv))
    from .importer import import_programs

    start = time.perf_counter()
    report = import_programs(args.src, args.category, args.out, args.split, args.test_fraction, args.seed,
                             progress=not args.quiet, taxonomy=args.taxonomy)
    if not args.quiet:
        for shape_id, why in report.failures:
            print(f"skipped {shape_id}: {why}", file=sys.stderr)
    train, test = len(report.written["train"]), len(report.written["test"])
    print(f"imported {train + test} {args.category} programs ({train} train, {test} test) to {report.folder}; "
          f"{len(report.failures)} skipped (listed in {report.folder / 'import_failures.txt'}); "
          f"{time.perf_counter() - start:.1f} s", file=sys.stderr)
    if not train + test:
        raise InputError(f"{args.src}: no program could be imported (first failure: {report.failures[0][1]})")
    return 0
