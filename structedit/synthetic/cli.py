"""``structedit synth``: write the synthetic chair/sofa/stool dataset (see ``writer``)."""
from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Sequence

from ..cli_util import make_parser
from ..errors import InputError
from .transfer import TUPLES_PER_COLUMN
from .variants import KINDS, NUM_VARIANTS


def build_parser() -> argparse.ArgumentParser:
    parser = make_parser("structedit synth", "Write the synthetic chair/sofa/stool dataset.")
    parser.add_argument("--out", required=True, help="output folder (new or empty, unless --overwrite)")
    parser.add_argument("--sources", type=int, default=200, help="source shapes per kind (96 variants each)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the parameters and the transfer tuples")
    parser.add_argument("--kinds", nargs="+", choices=KINDS, default=list(KINDS), help="kinds to generate")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="worker processes (default: the CPU count)")
    parser.add_argument("--tuples", type=int, default=TUPLES_PER_COLUMN,
                        help="edit-transfer tuples per column (from the test sources)")
    parser.add_argument("--overwrite", action="store_true", help="write into a non-empty folder")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


def main(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(list(argv))
    if args.tuples < 0:
        raise InputError(f"--tuples must be at least 0, got {args.tuples}")
    from .writer import write_dataset

    start = time.perf_counter()
    index = write_dataset(args.out, args.sources, args.seed, args.kinds, args.workers, args.tuples,
                          args.overwrite, progress=not args.quiet)
    shapes = len(index["kinds"]) * args.sources * NUM_VARIANTS
    print(f"wrote {shapes} shapes ({', '.join(index['kinds'])}; {index['train_sources']} train / "
          f"{args.sources - index['train_sources']} test sources) to {args.out} "
          f"in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return 0
