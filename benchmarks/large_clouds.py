"""Large clouds (real scans hold 10^5-10^6 points): how the points beyond the segmented subset are
labelled, and how long ``edit_pointcloud`` takes at 10^4-10^6 points.

``EditPipeline`` segments a seeded subset of ``MAX_SEGMENT_POINTS`` of a larger cloud; every other
point takes the part of the nearest segmented point (until 2026-12-24: of the nearest box surface,
``pipeline.backproject.nearest_leaf``).

- Labels: of each cloud segmented as the pipeline does, a seeded fifth of the points is held out and
  labelled both ways from the rest (their boxes / their points); reported, per data source and
  category, the share of held-out points given the part the segmenter gave them (a lower bound for
  a large cloud, whose 50,000 segmented points lie denser than the four fifths of these clouds).
  Sources, none seen in training: real PartNet structures of the ShapeAssembly import's test
  split (``--sa``, clouds on their part boxes), the furniture world's test split (``--furniture``,
  its part point sets), chair, stool and sofa meshes built here, the real PartNet chair.
- Speed: the whole command (``-n 8``, default options) on the examples' chair sampled with 10^4,
  10^5 and 10^6 points (``pipeline_speed.make_cloud``), as a binary PLY and as XYZ text, for each
  ``--tree`` (a checkout of this repository, imported through PYTHONPATH; default: this one), wall
  seconds and the command's peak RSS.

``python benchmarks/large_clouds.py [--tree /tmp/old_tree --tree .] [--points 10000 100000 1000000]``
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from furniture_routing import held_out_structures  # noqa: E402
from real_inputs import mesh_furniture, real_chair  # noqa: E402
from results import append_result, interval  # noqa: E402

HELD_OUT = 0.2


def label_agreement(pipe, points: np.ndarray, seed: int) -> tuple[float, float]:
    """(nearest box surface, nearest point): the shares of a held-out fifth of a segmented cloud
    (N, 3) whose part each rule gives back."""
    from scipy.spatial import cKDTree

    from pipeline.backproject import nearest_leaf

    source = pipe.segment(points, seed)
    unit, part = source.frame.to_unit(source.cloud.points), source.point_part
    held = np.random.default_rng(seed).random(len(unit)) < HELD_OUT
    by_box = nearest_leaf(source.shape, unit[held])
    by_point = part[~held][cKDTree(unit[~held]).query(unit[held])[1]]
    return float(np.mean(by_box == part[held])), float(np.mean(by_point == part[held]))


def label_rows(args) -> list[str]:
    from pipeline import EditPipeline

    pipe = EditPipeline.from_pretrained(force=True)
    sources: dict[str, list[np.ndarray]] = {}
    sources.update(held_out_structures(args.sa, args.furniture, args.per_category, args.seed))
    sources.update(mesh_furniture(args.meshes, args.seed))
    sources.update(real_chair())
    rows = ["| source | clouds | points | nearest box surface [95% interval] | nearest segmented point |",
            "|---|---|---|---|---|"]
    for name, clouds in sources.items():
        shares = np.array([label_agreement(pipe, c, i) for i, c in enumerate(clouds)])
        rows.append(f"| {name} | {len(clouds)} | {len(clouds[0])} | {interval(shares[:, 0], digits=3)} | "
                    f"{interval(shares[:, 1], digits=3)} |")
        print(rows[-1], flush=True)
    return rows


# the command, then its own peak RSS from /proc (Linux): a child's ru_maxrss starts at its parent's, this one's
# large after it wrote the clouds
COMMAND = ("import sys\nfrom pipeline.cli import edit_pointcloud_main\ncode = edit_pointcloud_main()\n"
           "print(next(l for l in open('/proc/self/status') if l.startswith('VmHWM')), file=sys.stderr)\n"
           "sys.exit(code)")


def run_command(tree: Path, argv: list[str]) -> tuple[float, float]:
    """(wall seconds, peak RSS MiB) of ``edit_pointcloud argv`` importing the package from ``tree``."""
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", COMMAND, *argv], env=dict(os.environ, PYTHONPATH=str(tree)),
                          cwd=tree, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    seconds = time.perf_counter() - start
    if done.returncode:
        raise RuntimeError(f"edit_pointcloud {' '.join(argv)} failed in {tree}: {done.stderr[-500:]}")
    return seconds, int(done.stderr.rsplit("VmHWM:", 1)[1].split()[0]) / 1024


def speed_rows(args) -> list[str]:
    import pipeline_speed

    from segmentation.point_io import read_cloud, write_cloud

    trees = [Path(t).resolve() for t in args.tree] or [HERE.parent]
    names = [subprocess.run(["git", "-C", str(t), "log", "-1", "--format=%h"], capture_output=True,
                            text=True).stdout.strip() or str(t) for t in trees]
    rows = ["| points | format | " + " | ".join(f"{n}: whole command s / peak RSS MiB" for n in names) + " |",
            "|---|---|" + "---|" * len(trees)]
    work = Path(tempfile.mkdtemp(prefix="large_clouds_"))
    for n in args.points:
        pipeline_speed.N_POINTS = n
        pipeline_speed.make_cloud(work / f"chair{n}.ply")
        write_cloud(read_cloud(work / f"chair{n}.ply"), work / f"chair{n}.xyz")
        for suffix in (".ply", ".xyz"):
            cells = []
            for tree in trees:
                seconds, rss = run_command(tree, [str(work / f"chair{n}{suffix}"), "-n", "8", "--seed", "0",
                                                  "--overwrite", "--out", str(work / "out")])
                cells.append(f"{seconds:.1f} / {rss:.0f}")
            rows.append(f"| {n:,} | {suffix[1:]} | " + " | ".join(cells) + " |")
            print(rows[-1], flush=True)
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sa", default="/work/data/sa", help="ShapeAssembly import (StructureNet folder)")
    p.add_argument("--furniture", default="/work/data/furniture", help="`structedit synth --family furniture` folder")
    p.add_argument("--per-category", type=int, default=20)
    p.add_argument("--meshes", type=int, default=9, help="built chair meshes (stools and sofas: a third)")
    p.add_argument("--points", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    p.add_argument("--tree", action="append", default=[], help="a checkout to time (repeatable; default: this one)")
    p.add_argument("--skip-labels", action="store_true")
    p.add_argument("--skip-speed", action="store_true")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    import torch

    torch.set_num_threads(1)
    warnings.simplefilter("ignore")
    if not args.skip_labels:
        rows = label_rows(args)
        append_result("Large clouds: the points beyond the segmented subset, labelled by box or by point", None,
                      "\n".join(rows) + f"\n\nEach cloud segmented as `EditPipeline` does (bundled models, `force`); "
                      f"a seeded {HELD_OUT:.0%} of its points held out and labelled from the rest by the nearest leaf "
                      "box surface (`nearest_leaf`, the rule before 2026-12-24) and by the nearest other point's "
                      "part (the rule since); a cell: the mean share given back the segmenter's part, bootstrap "
                      "95% interval over the clouds.")
    if not args.skip_speed:
        rows = speed_rows(args)
        append_result("Large clouds: `edit_pointcloud` whole command by cloud size", None,
                      "\n".join(rows) + "\n\n`edit_pointcloud CLOUD -n 8 --seed 0` (default options: preview, viewer, "
                      "contact step, one thread), the examples' chair sampled scan-like with that many points, one "
                      "run each; wall seconds (imports included) and the command's peak RSS.")


if __name__ == "__main__":
    main()
