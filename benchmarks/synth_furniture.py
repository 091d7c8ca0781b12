"""Benchmark: ``structedit synth --family furniture`` time, and the variety of what it makes.

1. ``write_furniture`` (the code of the command) writes --sources shapes per category to --out
   (default: a temporary folder, removed afterwards) with --workers processes; wall and CPU seconds.
2. Per category, over the written folder: shapes, nodes per shape (mean, max), leaves whose points
   are mostly off their box's faces (curved or round parts), distinct label-trees (siblings sorted),
   taxonomy nodes used, and the disk size.
3. Variety at scale: distinct label-trees among the first --variety shapes per category (built and
   assembled, no points), to show how the count grows with N.
4. With --reference DIR (a StructureNet folder, e.g. the ShapeAssembly import): the share of the
   written nodes whose label path never occurs in the reference's category, and those paths, for a
   model trained on the reference (it cannot name them).

    python benchmarks/synth_furniture.py [--sources 200] [--workers 1] [--variety 2000] [--out DIR]
                                         [--reference DIR]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from results import append_result

from structedit.datasets import StructureNetDataset
from structedit.quaternion import quat_to_matrix
from structedit.shapeassembly.importer import FOLDERS
from structedit.synthetic.furniture.assembly import assemble
from structedit.synthetic.furniture.writer import CATEGORIES, geo_folder, write_furniture
from structedit.taxonomy import load_taxonomy


def cpu_seconds() -> float:
    """User + system CPU time of this process and its reaped children."""
    return sum(r.ru_utime + r.ru_stime for r in map(resource.getrusage, (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)))


def label_tree(part) -> tuple:
    return (part.label, tuple(sorted(label_tree(c) for c in part.children)))


def off_box_share(points: np.ndarray, box: np.ndarray) -> float:
    """Share of a part's points that lie on none of its box's faces (1e-3 of the box's size)."""
    axes = quat_to_matrix(box[6:10] / np.linalg.norm(box[6:10]))
    local = np.abs((points - box[:3]) @ axes)
    return float(1 - (np.abs(local - box[3:6] / 2) < 1e-3 * max(box[3:6].max(), 1e-3)).any(1).mean())


def label_paths(root: Path, category: str) -> set[str]:
    """Every label path occurring in a StructureNet folder's category (JSON only, no validation)."""
    paths = set()
    for file in (root / FOLDERS[category]).glob("*.json"):
        stack = [(json.loads(file.read_text()), "")]
        while stack:
            node, parent = stack.pop()
            path = f"{parent}/{node['label']}" if parent else node["label"]
            paths.add(path)
            stack.extend((c, path) for c in node.get("children", []))
    return paths


def folder_stats(root: Path, category: str, reference: set[str] | None) -> dict:
    dataset = StructureNetDataset(root, "all", categories=[FOLDERS[category][: -len("_hier")]])
    taxonomy = load_taxonomy(CATEGORIES[category][1])
    nodes, trees, used, curved, leaves, unseen = [], set(), set(), 0, 0, 0
    for shape_id, shape in zip(dataset.ids(), dataset.shapes()):
        nodes.append(shape.num_nodes())
        trees.add(label_tree(shape.root))
        used.update(path for path, _ in shape.walk())
        unseen += sum(reference is not None and path not in reference for path, _ in shape.walk())
        with np.load(root / geo_folder(category) / f"{shape_id}.npz") as npz:
            points = npz["parts"].astype(np.float64)
        for leaf in shape.leaves():
            leaves += 1
            curved += off_box_share(points[leaf.id], leaf.box) > 0.5
    size = sum(p.stat().st_size for f in (FOLDERS[category], geo_folder(category)) for p in (root / f).iterdir())
    return {"shapes": len(nodes), "nodes": (float(np.mean(nodes)), max(nodes)), "trees": len(trees),
            "used": (len(used), taxonomy.num_sem), "curved": curved / max(leaves, 1), "mb": size / 2 ** 20,
            "unseen": (unseen / sum(nodes), sorted(used - reference) if reference is not None else [])}


def variety(category: str, n: int, seed: int) -> int:
    build, taxonomy = CATEGORIES[category]
    stream = list(CATEGORIES).index(category)
    return len({label_tree(assemble(build(np.random.default_rng([seed, stream, i])), taxonomy, "x")[0].root)
                for i in range(n)})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sources", type=int, default=200)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--variety", type=int, default=2000)
    parser.add_argument("--out", help="keep the folder here (default: a temporary one)")
    parser.add_argument("--reference", help="a StructureNet folder whose label paths to compare with")
    args = parser.parse_args()
    tmp = None if args.out else tempfile.mkdtemp(prefix="furniture_bench_")
    out = Path(args.out or tmp) / ("" if args.out else "set")
    load_before = os.getloadavg()[0]
    try:
        wall, cpu = time.perf_counter(), cpu_seconds()
        write_furniture(out, args.sources, args.seed, workers=args.workers, progress=False)
        wall, cpu = time.perf_counter() - wall, cpu_seconds() - cpu
        rows, unseen = [], []
        for category in CATEGORIES:
            reference = label_paths(Path(args.reference), category) if args.reference else None
            s = folder_stats(out, category, reference)
            if reference is not None:
                unseen.append(f"- {category}: {s['unseen'][0]:.1%} of the nodes have a label path absent from "
                              f"{args.reference}: {', '.join(s['unseen'][1]) or 'none'}")
            many = variety(category, args.variety, args.seed) if args.variety else 0
            rows.append(f"| {category} | {s['shapes']} | {s['nodes'][0]:.1f} / {s['nodes'][1]} | {s['curved']:.0%} | "
                        f"{s['trees']} | {many} / {args.variety} | {s['used'][0]} / {s['used'][1]} | {s['mb']:.0f} |")
    finally:
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)
    table = (f"`structedit synth --family furniture --sources {args.sources} --seed {args.seed} --workers {args.workers}`: "
             f"**{wall:.0f} s wall** ({wall / 60:.1f} min; goal < 15 min), {cpu:.0f} s CPU, "
             f"{3 * args.sources} shapes; 1-min load average before/after {load_before:.1f} / {os.getloadavg()[0]:.1f}.\n\n"
             "| category | shapes | nodes mean / max | leaves mostly off their box faces | distinct label-trees "
             f"| distinct label-trees in the first {args.variety} | taxonomy nodes used | MB |\n"
             "|---|---|---|---|---|---|---|---|\n" + "\n".join(rows)
             + ("\n\n" + "\n".join(unseen) if unseen else ""))
    append_result("Furniture synth: time and variety", None, table)


if __name__ == "__main__":
    main()
