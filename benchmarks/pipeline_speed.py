"""Speed and memory of the main job on a 10,000-point cloud with 8 edits (bundled weights, CPU).

- ``edit_pointcloud cloud.ply -n 8`` as a fresh process (start-up, imports, model loading, writing
  8 clouds, shapes, preview and summary), with and without the preview; peak RSS of the child;
- a warm ``EditPipeline.generate(cloud, n=8)`` in this process (models loaded, one warm-up run),
  split into its steps (segment, propose deltas, apply + back-project), with one CPU thread (the
  CLI's default, torch and numpy's BLAS) and with torch's own default count; peak RSS of this process.

The machine is shared, so its load average and the time of a bare ``import torch`` are reported too.

``python benchmarks/pipeline_speed.py [--runs 3]``
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "examples"))
from results import append_result  # noqa: E402

N_POINTS = 10_000


def make_cloud(path: Path) -> None:
    """The examples' chair (test source 190), sampled with 10,000 points."""
    import make_examples

    make_examples.N_POINTS = N_POINTS
    from segmentation.point_io import write_cloud

    write_cloud(make_examples.example_cloud(make_examples.example_shape(*make_examples.CLOUDS["chair.ply"]), 0), path)


def torch_default_threads() -> int:
    """The thread count torch picks by itself in a fresh process."""
    out = subprocess.run([sys.executable, "-c", "import torch; print(torch.get_num_threads())"],
                         check=True, capture_output=True, text=True)
    return int(out.stdout)


def time_command(argv: list[str], runs: int) -> tuple[float, float]:
    """Median wall seconds of ``argv`` and the children's peak RSS (MiB)."""
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
        times.append(time.perf_counter() - start)
    return statistics.median(times), resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--segmenter", default=None, help="segmenter weights (default: bundled)")
    parser.add_argument("--editor", default=None, help="StructEdit weights (default: the CLI's default editor)")
    parser.add_argument("--print-only", action="store_true", help="print the table, do not append it to RESULTS.md")
    args = parser.parse_args(argv)
    weights = (["--editor", args.editor] if args.editor else []) + (["--segmenter", args.segmenter] if args.segmenter else [])
    load_avg = os.getloadavg()[0]
    work = Path(tempfile.mkdtemp(prefix="pipeline_speed_"))
    cloud = work / "chair10k.ply"
    make_cloud(cloud)
    exe = str(Path(sys.executable).with_name("edit_pointcloud"))
    base = [exe, str(cloud), "-n", "8", "--seed", "0", "--overwrite", *weights]
    torch_import, _ = time_command([sys.executable, "-c", "import torch"], args.runs)
    cli_full, rss_full = time_command(base + ["--out", str(work / "a")], args.runs)
    cli_bare, rss_bare = time_command(base + ["--out", str(work / "b"), "--no-preview"], args.runs)

    from pipeline import EditPipeline
    from structedit.cli_util import set_cpu_threads

    start = time.perf_counter()
    pipe = EditPipeline.from_pretrained(segmenter=args.segmenter, **({"editor": args.editor} if args.editor else {}))
    pipe.load()
    load_s = time.perf_counter() - start
    source_cloud = pipe.read(cloud)
    med = statistics.median
    warm = {}
    for threads in (1, torch_default_threads()):
        set_cpu_threads(threads)
        pipe.generate(source_cloud, n=8, seed=0)  # warm-up
        warm[threads] = {"generate": [], "segment": [], "propose deltas": [], "apply + back-project": []}
        for i in range(max(args.runs, 5)):
            t0 = time.perf_counter()
            source = pipe.segment(source_cloud, seed=i)
            t1 = time.perf_counter()
            deltas = pipe.propose_deltas(source.shape, 8, seed=i)
            t2 = time.perf_counter()
            pipe.apply(source, deltas, seed=i)
            t3 = time.perf_counter()
            for k, v in zip(warm[threads], (t3 - t0, t1 - t0, t2 - t1, t3 - t2)):
                warm[threads][k].append(v)
    rss_self = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    warm_rows = [f"| warm `EditPipeline.generate(cloud, n=8)`, {t} CPU thread{'s' if t > 1 else ''} (median of "
                 f"{len(v['generate'])}): total / segment / propose deltas / apply + back-project | "
                 + " / ".join(f"{med(x):.3f}" for x in v.values()) + " s |" for t, v in warm.items()]
    table = "| measurement | value |\n|---|---|\n" + "\n".join([
        f"| load average (1 min) when the benchmark started | {load_avg:.1f} |",
        f"| `edit_pointcloud` 10k points, 8 edits, whole command, 1 thread (median of {args.runs}) | {cli_full:.2f} s |",
        f"| the same with `--no-preview` | {cli_bare:.2f} s |",
        f"| for reference: `python -c 'import torch'` on this machine now | {torch_import:.2f} s |",
        f"| peak RSS of the command | {max(rss_full, rss_bare):.0f} MiB |",
        f"| loading the segmenter and StructEdit in-process | {load_s:.2f} s |",
        *warm_rows,
        f"| peak RSS of the warm process | {rss_self:.0f} MiB |",
    ])
    if args.print_only:
        print(table)
        return
    append_result("Pipeline: edit_pointcloud speed and memory (10,000 points, 8 edits)",
                  "python " + " ".join(["benchmarks/pipeline_speed.py", *(argv or sys.argv[1:])]), table)


if __name__ == "__main__":
    main()
