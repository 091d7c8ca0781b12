"""Wall and CPU time of ``structedit evaluate`` for this tree and, optionally, an older checkout.

    python benchmarks/eval_speed.py --data /work/data/synth12 --tasks generate recon \\
        [--before /path/to/old/checkout] [-- extra evaluate options]

Each run is ``structedit evaluate --task T --data DIR --json TMP ... --quiet`` in a fresh process
whose PYTHONPATH is the tree timed; CPU time is the children's user + system time (all worker
processes). The machine is shared: the 1-minute load average before each run is recorded.
"""
from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from results import append_result  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def timed_run(tree: Path, argv: list[str]) -> tuple[float, float]:
    """(wall s, CPU s) of ``python -m structedit.evaluate argv`` with ``tree`` on PYTHONPATH."""
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "structedit.evaluate", *argv], env=env, check=True,
                   stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main(argv: list[str]) -> int:
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    argv = argv[: argv.index("--")] if "--" in argv else argv
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--data", required=True)
    p.add_argument("--tasks", nargs="+", default=["generate", "recon"], choices=["generate", "recon", "transfer"])
    p.add_argument("--before", help="an older checkout to time first (its repository root)")
    args = p.parse_args(argv)
    trees = ([("before", Path(args.before))] if args.before else []) + [("after", ROOT)]
    rows = ["| task | tree | wall s | CPU s | load average (1 min) at start |", "|---|---|---:|---:|---:|"]
    with tempfile.TemporaryDirectory() as tmp:
        for task in args.tasks:
            for label, tree in trees:
                load = os.getloadavg()[0]
                wall, cpu = timed_run(tree, ["--task", task, "--data", args.data, "--json",
                                             str(Path(tmp) / f"{task}.json"), "--quiet", *extra])
                rows.append(f"| {task} | {label} ({tree}) | {wall:.1f} | {cpu:.1f} | {load:.1f} |")
                print(rows[-1], flush=True)
    command = "python benchmarks/eval_speed.py " + " ".join(sys.argv[1:])
    append_result("Evaluation speed: structedit evaluate on a synthetic folder", command, "\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
