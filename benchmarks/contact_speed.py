"""Cost of the contact step and of back-projection inside ``EditPipeline.apply`` (10,000-point
example chair, 8 edits, bundled weights, one thread), optionally against another tree.

Per ``apply`` of 8 deltas to one segmented source: its wall time (median of ``--runs``, no
profiler), and from cProfile (so with its overhead) the cumulative time of the contact step (its
per-source set-up: ``touching_pairs``, ``contact_anchors``, ``part_samples``; per edit:
``leaf_samples``, ``hold_contacts``) and of ``backproject``. Functions are found by name, so the
same script measures an older tree: ``--base DIR`` runs it there too (``PYTHONPATH=DIR``, a
subprocess), alternating with this tree ``--rounds`` times, so both see the same machine load.

``python benchmarks/contact_speed.py [--runs 5] [--base DIR] [--rounds 3] [--print-only]``
"""
from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from pipeline_speed import make_cloud  # noqa: E402
from results import append_result  # noqa: E402

CONTACT = ("touching_pairs", "contact_anchors", "part_samples", "leaf_samples", "hold_contacts")


def measure(runs: int) -> dict[str, float]:
    """Seconds per ``apply`` of 8 edits: wall, contact step and back-projection (profiled)."""
    import torch

    from pipeline import EditPipeline

    torch.set_num_threads(1)
    warnings.simplefilter("ignore")
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "chair10k.ply"
        make_cloud(path)
        pipe = EditPipeline.from_pretrained()
        source = pipe.segment(path, seed=0)
    deltas = pipe.propose_deltas(source.shape, 8, seed=0)
    pipe.apply(source, deltas, seed=0)  # warm-up
    walls = []
    for _ in range(runs):
        start = time.perf_counter()
        pipe.apply(source, deltas, seed=0)
        walls.append(time.perf_counter() - start)
    profile = cProfile.Profile()
    profile.enable()
    for _ in range(runs):
        pipe.apply(source, deltas, seed=0)
    profile.disable()
    stats = pstats.Stats(profile).stats

    def cumulative(names):
        return sum(v[3] for k, v in stats.items() if k[2] in names) / runs

    return {"apply": statistics.median(walls), "contact": cumulative(CONTACT), "backproject": cumulative(("backproject",))}


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=5, help="applies per measurement (default 5)")
    p.add_argument("--base", default=None, help="another tree (e.g. a git archive of main) to measure alternately")
    p.add_argument("--rounds", type=int, default=3, help="alternations with --base (default 3)")
    p.add_argument("--json", action="store_true", help="print one measurement as JSON (used for --base)")
    p.add_argument("--print-only", action="store_true", help="print the table, do not append it to RESULTS.md")
    args = p.parse_args(argv)
    if args.json:
        print(json.dumps(measure(args.runs)))
        return
    load = os.getloadavg()[0]
    trees = {"this tree": str(HERE.parent)} | ({"base": str(Path(args.base).resolve())} if args.base else {})
    found: dict[str, list[dict]] = {name: [] for name in trees}
    for _ in range(args.rounds if args.base else 1):
        for name, root in trees.items():
            env = {**os.environ, "PYTHONPATH": root, "OMP_NUM_THREADS": "1"}
            out = subprocess.run([sys.executable, __file__, "--json", "--runs", str(args.runs)], env=env, cwd=root,
                                 check=True, capture_output=True, text=True).stdout
            found[name].append(json.loads(out.strip().splitlines()[-1]))
    rows = ["| tree | apply of 8 edits, wall | contact step (profiled) | backproject (profiled) |", "|---|---|---|---|"]
    for name, values in found.items():
        cells = [statistics.median(v[key] for v in values) for key in ("apply", "contact", "backproject")]
        rows.append(f"| {name} ({trees[name]}) | " + " | ".join(f"{c:.3f} s" for c in cells) + " |")
    table = (f"Load average (1 min) at the start: {load:.1f}. Seconds per `EditPipeline.apply` of 8 edits to the "
             f"10,000-point example chair, one thread; medians over {len(next(iter(found.values())))} alternating "
             f"round(s) of {args.runs} applies each.\n\n" + "\n".join(rows))
    if args.print_only:
        print(table)
        return
    append_result("Contact step: cost inside EditPipeline.apply", "python " + " ".join(
        ["benchmarks/contact_speed.py", *(argv or sys.argv[1:])]), table)


if __name__ == "__main__":
    main()
