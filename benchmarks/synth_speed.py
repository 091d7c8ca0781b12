"""Benchmark: write the full synthetic set, then check the delta round trip over all of it.

1. ``write_dataset`` (the code of ``structedit synth``) writes --sources sources x 96 variants x 3 kinds
   (57,600 shapes for 200) to --out (default: a temporary folder, removed afterwards).
2. Round trip: every shape S of the set, read back from its file, is paired with T = another variant
   of the same source and kind, drawn uniformly (seeded by seed, kind, source); the check is
   ``shapes_equal(apply_delta(S, compute_delta(S, T)), T)`` at atol 1e-5. Sources are spread over a
   process pool (one torch thread per worker: tiny torch ops with several threads are many times
   slower on a busy machine). Times include reading the files.

Prints a markdown table (wall and CPU seconds of all processes, since the machine may be shared) and
appends it to benchmarks/RESULTS.md.

    python benchmarks/synth_speed.py [--out DIR] [--sources 200] [--workers N]
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import resource
import shutil
import sys
import tempfile
import time
from pathlib import Path

from results import append_result

VARIANTS = 96


def cpu_seconds() -> float:
    """User + system CPU time of this process and its reaped children."""
    total = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        r = resource.getrusage(who)
        total += r.ru_utime + r.ru_stime
    return total


def init_worker() -> None:
    import torch

    torch.set_num_threads(1)


def round_trip_block(task: tuple[str, str, int, int]) -> tuple[int, list[str], float]:
    """task = (dataset dir, kind, seed, source) -> (pairs, failing "S->T" ids, seconds in compute_delta)."""
    import numpy as np

    from structedit import apply_delta, compute_delta, load_shape
    from structedit.shape import shapes_equal

    root, kind, seed, source = task
    shapes = [load_shape(Path(root) / kind / f"{source * VARIANTS + v:05d}.json", "synthetic")
              for v in range(VARIANTS)]
    rng = np.random.default_rng([seed, 99, ("chair", "sofa", "stool").index(kind), source])
    partners = (np.arange(VARIANTS) + rng.integers(1, VARIANTS, size=VARIANTS)) % VARIANTS  # never itself
    failures, delta_seconds = [], 0.0
    for v, t in enumerate(partners):
        start = time.perf_counter()
        delta = compute_delta(shapes[v], shapes[t])
        delta_seconds += time.perf_counter() - start
        if not shapes_equal(apply_delta(shapes[v], delta).root, shapes[t].root, 1e-5):
            failures.append(f"{kind}/{source * VARIANTS + v:05d}->{source * VARIANTS + int(t):05d}")
    return VARIANTS, failures, delta_seconds


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="dataset folder (new or empty); default: a temporary one, removed")
    parser.add_argument("--sources", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()

    from tqdm import tqdm

    from structedit.synthetic.variants import KINDS
    from structedit.synthetic.writer import write_dataset

    temp = None if args.out else tempfile.mkdtemp(prefix="synth_bench_")
    out = Path(args.out or temp) / "synth"
    load_before = os.getloadavg()[0]
    try:
        wall, cpu = time.perf_counter(), cpu_seconds()
        write_dataset(out, args.sources, args.seed, KINDS, args.workers)
        gen_wall, gen_cpu = time.perf_counter() - wall, cpu_seconds() - cpu
        shapes = args.sources * VARIANTS * len(KINDS)

        tasks = [(str(out), kind, args.seed, s) for kind in KINDS for s in range(args.sources)]
        pairs, failures, delta_seconds = 0, [], 0.0
        wall, cpu = time.perf_counter(), cpu_seconds()
        with multiprocessing.get_context().Pool(args.workers, initializer=init_worker) as pool, \
                tqdm(total=shapes, unit="pair", file=sys.stderr, desc="round trip") as bar:
            for n, failed, seconds in pool.imap_unordered(round_trip_block, tasks):
                pairs += n
                failures += failed
                delta_seconds += seconds
                bar.update(n)
            pool.close()
            pool.join()
        rt_wall, rt_cpu = time.perf_counter(), cpu_seconds()
        rt_wall, rt_cpu = rt_wall - wall, rt_cpu - cpu
    finally:
        if temp:
            shutil.rmtree(temp, ignore_errors=True)

    table = "\n".join([
        "| stage | items | wall s | CPU s (all processes) | items / wall s | failures |",
        "|---|---:|---:|---:|---:|---:|",
        f"| generate + write ({args.sources} sources x 96 x 3 kinds) | {shapes} shapes | {gen_wall:.1f} | "
        f"{gen_cpu:.1f} | {shapes / gen_wall:.0f} | - |",
        f"| delta round trip (read S, T; compute, apply, compare) | {pairs} pairs | {rt_wall:.1f} | {rt_cpu:.1f} | "
        f"{pairs / rt_wall:.0f} | {len(failures)} |",
        "",
        f"workers: {args.workers}; load average at start: {load_before:.2f}; time inside compute_delta: "
        f"{delta_seconds:.1f} s summed over workers ({1000 * delta_seconds / max(pairs, 1):.1f} ms / pair, wall)",
    ])
    if failures:
        table += "\n\nfirst failures: " + ", ".join(failures[:10])
    command = "python benchmarks/synth_speed.py" + (f" --sources {args.sources}" if args.sources != 200 else "")
    append_result("Synthetic dataset: generation speed and delta round trip", command, table)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
