"""Speed of the core operations: geo_distance, struct_distance, compute_delta/apply_delta, load_shape.

Pairs are random edits of random trees in the synthetic taxonomy (tests/core_fixtures.py), about
the size of the synthetic chairs, plus the StructureNet example chair when the shared data exists.
Prints a markdown table (median and 90th percentile per call) and appends it to RESULTS.md.

    python benchmarks/core_speed.py [--pairs 50] [--seed 0]
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from core_fixtures import EXAMPLE, random_edit, random_shape  # noqa: E402
from results import append_result  # noqa: E402

from structedit import apply_delta, compute_delta, geo_distance, load_shape, save_shape, struct_distance  # noqa: E402
from structedit.distances import _cache  # noqa: E402


def timed(fn, args_list) -> np.ndarray:
    """Milliseconds per call of ``fn(*args)`` for each args in the list."""
    out = []
    for args in args_list:
        t0 = time.perf_counter()
        fn(*args)
        out.append((time.perf_counter() - t0) * 1000)
    return np.array(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    rng = np.random.default_rng(args.seed)
    pairs = []
    while len(pairs) < args.pairs:
        s = random_shape(rng, 4)
        if 8 <= s.num_nodes() <= 40:
            pairs.append((s, random_edit(s, rng, 3)))
    nodes = np.mean([s.num_nodes() for s, _ in pairs])

    def geo_uncached(a, b):
        _cache.clear()
        geo_distance(a, b)

    rows = [
        ("geo_distance (2048 points, fresh samples)", timed(geo_uncached, pairs)),
        ("geo_distance (samples cached)", (timed(geo_distance, pairs), timed(geo_distance, pairs))[1]),
        ("struct_distance", timed(struct_distance, pairs)),
        ("compute_delta", timed(compute_delta, pairs)),
        ("apply_delta", timed(apply_delta, [(s, compute_delta(s, t)) for s, t in pairs])),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        files = []
        for i, (s, _) in enumerate(pairs):
            files.append((Path(tmp) / f"{i}.json",))
            save_shape(s, files[-1][0])
        rows.append(("load_shape (random trees)", timed(load_shape, files)))
    if EXAMPLE.exists():
        ex = load_shape(EXAMPLE)
        other = random_edit(ex, rng, 0)
        other.root.children[0].box[:3] += 0.05
        rows.append(("load_shape (example chair, 13 nodes)", timed(load_shape, [(EXAMPLE,)] * args.pairs)))
        rows.append(("geo_distance (example chair, fresh samples)", timed(geo_uncached, [(ex, other)] * args.pairs)))
        rows.append(("struct_distance (example chair)", timed(struct_distance, [(ex, other)] * args.pairs)))
    load = os.getloadavg()[0]
    table = [f"Shapes: {args.pairs} random trees of the synthetic taxonomy ({nodes:.1f} nodes on average) "
             f"and one edit of each; torch 1 thread; load average {load:.1f} when it finished "
             f"(the machine is shared: timings grow with the load).", "",
             "| operation | median ms | p90 ms |", "|---|---:|---:|"]
    table += [f"| {name} | {np.median(t):.2f} | {np.percentile(t, 90):.2f} |" for name, t in rows]
    append_result("Core operation speed", f"python benchmarks/core_speed.py --pairs {args.pairs} --seed {args.seed}",
                  "\n".join(table))


if __name__ == "__main__":
    main()
