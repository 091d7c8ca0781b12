"""Our ShapeAssembly executor against the original's executions (reference_exec, 100 programs per category).

For every reference program: the leaves must come out in the same order with the same names and
block; the error is the largest absolute difference over centre, size and the three axis vectors.
Prints a table per category and appends it to benchmarks/RESULTS.md (``--no-append`` to skip).

    python benchmarks/shapeassembly_executor.py [--data ../shared/data/shapeassembly]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import append_result  # noqa: E402

from structedit.shapeassembly import ProgramError, execute_file  # noqa: E402

DEFAULT_DATA = next((p / "shared" / "data" / "shapeassembly" for p in Path(__file__).resolve().parents[1:4]
                     if (p / "shared").is_dir()), Path("../shared/data/shapeassembly"))  # ../shared beside the checkout
CATEGORIES = ("chair", "table", "storage")
GOAL = 1e-4


def compare(path: Path, reference: dict) -> tuple[float, str | None]:
    """(max abs error, None) or (inf, why the leaves do not correspond)."""
    try:
        result = execute_file(path)
    except ProgramError as e:
        return float("inf"), str(e)
    ref = reference["leaves"]
    if len(ref) != len(result.leaves):
        return float("inf"), f"{len(result.leaves)} leaves, reference {len(ref)}"
    worst = 0.0
    for ours, theirs in zip(result.leaves, ref):
        if (ours.name, ours.block) != (theirs["name"], theirs["program"]):
            return float("inf"), f"leaf {ours.block}/{ours.name}, reference {theirs['program']}/{theirs['name']}"
        mine = np.concatenate([ours.center, ours.size, ours.axes.T.ravel()])
        target = np.concatenate([theirs["center"], theirs["size"], theirs["xdir"], theirs["ydir"], theirs["zdir"]])
        worst = max(worst, float(np.abs(mine - target).max()))
    return worst, None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA, help="the shapeassembly data folder")
    parser.add_argument("--no-append", action="store_true", help="print only, do not append to RESULTS.md")
    args = parser.parse_args()
    rows, failures = [], []
    start = time.perf_counter()
    for category in CATEGORIES:
        errors = []
        for ref_path in sorted((args.data / "reference_exec" / category).glob("*.json"), key=lambda p: int(p.stem)):
            reference = json.loads(ref_path.read_text())
            error, why = compare(args.data / category / f"{ref_path.stem}.txt", reference)
            errors.append(error)
            if why is not None or error > GOAL:
                failures.append(f"{category}/{ref_path.stem}: {why or f'max error {error:.2e}'}")
        errors = np.array(errors)
        finite = errors[np.isfinite(errors)]
        rows.append(f"| {category} | {len(errors)} | {int((errors <= GOAL).sum())} | "
                    f"{finite.max() if len(finite) else float('nan'):.2e} | {np.median(finite):.2e} |")
    seconds = time.perf_counter() - start
    table = ("| category | programs | within 1e-4 | max error | median error |\n|---|---|---|---|---|\n"
             + "\n".join(rows)
             + f"\n\nMax absolute difference over leaf centre, size and axes (program units), leaves matched in "
               f"order by block and name; {seconds:.1f} s for all programs (machine shared with other jobs).")
    if failures:
        table += "\n\nOff target:\n" + "\n".join(f"- {f}" for f in failures)
    if args.no_append:
        print(table)
    else:
        append_result("ShapeAssembly executor vs the original's reference executions", None, table)
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
