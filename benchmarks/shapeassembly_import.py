"""Import every ShapeAssembly train program into a StructureNet folder; counts per category and timing.

Runs what ``structedit import-shapeassembly SRC --category C --out OUT`` runs (default split: all,
15% held out as test, seed 0) for chair, table and storage, and appends per category: programs,
imported (train / test), skipped by reason, seconds and the load average.

    python benchmarks/shapeassembly_import.py --out /work/data/sa [--data ../shared/data/shapeassembly]
"""
from __future__ import annotations

import argparse
import collections
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import append_result  # noqa: E402
from shapeassembly_executor import CATEGORIES, DEFAULT_DATA  # noqa: E402

from structedit.shapeassembly.importer import import_programs  # noqa: E402


def reason(message: str) -> str:
    """A failure message reduced to its kind."""
    if "children, at most" in message:
        return "a node with more than 10 children"
    return message.split(": ", 2)[-1][:60]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="output StructureNet folder")
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA, help="the shapeassembly data folder")
    parser.add_argument("--test-fraction", type=float, default=0.15)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-append", action="store_true", help="print only, do not append to RESULTS.md")
    args = parser.parse_args()
    rows, total = [], collections.Counter()
    for category in CATEGORIES:
        start = time.perf_counter()
        report = import_programs(args.data / category, category, args.out, "all", args.test_fraction, args.seed)
        seconds = time.perf_counter() - start
        train, test = len(report.written["train"]), len(report.written["test"])
        programs = train + test + len(report.failures)
        why = collections.Counter(reason(m) for _, m in report.failures)
        skipped = "; ".join(f"{n} {r}" for r, n in why.most_common()) or "none"
        share = 100 * (train + test) / programs
        rows.append(f"| {category} | {report.folder.name} | {programs} | {train + test} ({share:.1f}%) "
                    f"| {train} | {test} | {skipped} | {seconds:.0f} | {os.getloadavg()[0]:.1f} |")
        total.update(programs=programs, train=train, test=test, seconds=seconds)
    table = ("| category | folder | programs | imported | train | test | skipped | seconds | load (1 min) |\n"
             "|---|---|---|---|---|---|---|---|---|\n" + "\n".join(rows)
             + f"\n| all | | {total['programs']} | {total['train'] + total['test']} | {total['train']} "
               f"| {total['test']} | | {total['seconds']:.0f} | |"
             + f"\n\nTest split: our own, {args.test_fraction:.0%} of each category's ids by seeded hash (seed "
               f"{args.seed}); only PartNet's train programs are public. One process, one thread, on a machine "
               "shared with other jobs (load average in the last column).")
    if args.no_append:
        print(table)
    else:
        append_result("ShapeAssembly import: programs -> StructureNet folders", None, table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
