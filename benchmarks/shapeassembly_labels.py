"""ShapeAssembly labeller: accuracy on shapes with known labels (SYNTHETIC ONLY) and label counts on real programs.

1. Synthetic chairs, sofas and stools (``structedit synth``; test split, every ``--stride``-th shape)
   are turned into the executor's output form: leaf cuboids in a tree of sub-programs. Two forms:
   ``hierarchy`` (every internal node with two or more children is a sub-program, single-child
   chains collapsed, as ShapeAssembly does) and ``flat`` (all leaves in the root block, as many real
   programs are). The labeller labels them back; the synthetic labels are mapped to PartNet chair
   paths (``SYNTH_TO_PARTNET``). Per-label accuracy = the fraction of the leaves of that true label
   that get it, at level 1 (chair_back, chair_seat, ...) and at the leaf path.
2. Real programs (``--real-per-category`` per category, the first by id): how many shapes get each
   level-1 label (no ground truth; a sanity check).

    python benchmarks/shapeassembly_labels.py [--synth /work/data/synth] [--data ../shared/data/shapeassembly]
"""
from __future__ import annotations

import argparse
import collections
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import append_result  # noqa: E402
from shapeassembly_executor import DEFAULT_DATA  # noqa: E402

from structedit.datasets import SynthDataset  # noqa: E402
from structedit.quaternion import quat_to_matrix  # noqa: E402
from structedit.shape import Part, ShapeError  # noqa: E402
from structedit.shapeassembly import ProgramError, execute_file  # noqa: E402
from structedit.shapeassembly.executor import ExecNode, ExecutedProgram, PlacedCuboid  # noqa: E402
from structedit.shapeassembly.labels import leaf_labels, label_program  # noqa: E402

SYNTH_TO_PARTNET = {
    "chair/chair_seat": "chair/chair_seat/seat_surface/seat_single_surface",
    "chair/chair_base/leg": "chair/chair_base/regular_leg_base/leg",
    "chair/chair_base/bar_stretcher": "chair/chair_base/regular_leg_base/bar_stretcher",
    "chair/chair_arm/armrest": "chair/chair_arm/arm_horizontal_bar",
    "chair/chair_arm/armsupport": "chair/chair_arm/arm_near_vertical_bar",
}  # the back's labels are PartNet paths already
LEVEL1 = {"chair": 1, "table": 2, "storage": 2}


def placed(part: Part, name: str) -> PlacedCuboid:
    return PlacedCuboid(name, "synthetic", part.center.copy(), part.size.copy(), quat_to_matrix(part.quat))


def executed_form(root: Part, flat: bool) -> tuple[ExecutedProgram, list[str]]:
    """The shape as an executed program, and the true PartNet label path of each leaf in output order."""
    truths: list[str] = []
    leaves: list[PlacedCuboid] = []

    def leaf(path: str, part: Part) -> ExecNode:
        truths.append(SYNTH_TO_PARTNET.get(path, path))
        leaves.append(placed(part, f"cube{len(leaves)}"))
        return ExecNode(leaves[-1])

    def build(path: str, part: Part) -> ExecNode:
        while len(part.children) == 1:
            part = part.children[0]
            path = f"{path}/{part.label}"
        if part.is_leaf:
            return leaf(path, part)
        node = ExecNode(placed(part, f"Program_{path}"), f"Program_{path}")
        node.children = [build(f"{path}/{c.label}", c) for c in part.children]
        return node

    world = PlacedCuboid("bbox", "Program_0", np.zeros(3), np.zeros(3), np.eye(3))
    top = ExecNode(world, "Program_0")
    if flat:
        top.children = [leaf(path, p) for path, p in root.walk() if p.is_leaf]
    else:
        top.children = [build(f"{root.label}/{c.label}", c) for c in root.children]
    corners = np.stack([c.center + np.abs(c.axes) @ (c.size / 2) * s for c in leaves for s in (-1, 1)])
    world.size = 2 * np.abs(corners).max(0)  # the synthetic shapes are centred on their bounds
    return ExecutedProgram(top, leaves, "synthetic"), truths


def per_label(truth: list[str], guess: list[str]) -> tuple[dict[str, tuple[int, int]], int, int]:
    counts: dict[str, list[int]] = collections.defaultdict(lambda: [0, 0])
    for t, g in zip(truth, guess):
        counts[t][0] += int(t == g)
        counts[t][1] += 1
    return {k: tuple(v) for k, v in counts.items()}, sum(v[0] for v in counts.values()), len(truth)


def synthetic_tables(root: Path, stride: int, split: str) -> str:
    data = SynthDataset(root, split)
    out = []
    for flat in (False, True):
        level1_t, level1_g, leaf_t, leaf_g, kinds = [], [], [], [], []
        for kind in data.kinds:
            for shape_id in data.ids(kind)[::stride]:
                executed, truth = executed_form(data.load(kind, shape_id).root, flat)
                guess = [p for p, _ in leaf_labels(executed, "chair")]
                leaf_t += truth
                leaf_g += guess
                level1_t += ["/".join(p.split("/")[:2]) for p in truth]
                level1_g += ["/".join(p.split("/")[:2]) for p in guess]
                kinds += [kind] * len(truth)
        form = "flat" if flat else "hierarchy"
        for name, truth, guess in (("level 1", level1_t, level1_g), ("leaf", leaf_t, leaf_g)):
            counts, right, total = per_label(truth, guess)
            rows = [f"| {form} | {name} | {label} | {n} | {ok / n:.3f} |" for label, (ok, n) in sorted(counts.items())]
            by_kind = ", ".join(
                f"{k} {np.mean([t == g for t, g, kk in zip(truth, guess, kinds) if kk == k]):.3f}" for k in data.kinds)
            rows.append(f"| {form} | {name} | **all leaves** | {total} | **{right / total:.3f}** ({by_kind}) |")
            out += rows
    header = "| form | level | true label | leaves | accuracy |\n|---|---|---|---|---|\n"
    return header + "\n".join(out)


def real_table(data: Path, per_category: int) -> str:
    rows = []
    for category in ("chair", "table", "storage"):
        files = sorted((data / category).glob("*.txt"), key=lambda p: int(p.stem))[:per_category]
        shapes_with, failed, too_many = collections.Counter(), 0, 0
        for f in files:
            try:
                executed = execute_file(f)
            except ProgramError:
                failed += 1
                continue
            depth = LEVEL1[category]
            labels = {p.split("/")[depth] for p, _ in leaf_labels(executed, category)}
            shapes_with.update(labels)
            try:
                label_program(executed, category)
            except ShapeError:
                too_many += 1
        counts = ", ".join(f"{k} {v}" for k, v in shapes_with.most_common())
        rows.append(f"| {category} | {len(files)} | {failed} | {too_many} | {counts} |")
    return ("| category | programs | failed | over the tree limits | shapes with each level-1 label |\n"
            "|---|---|---|---|---|\n" + "\n".join(rows))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--synth", type=Path, default=Path("/work/data/synth"), help="a structedit synth folder")
    parser.add_argument("--stride", type=int, default=10, help="every n-th shape of each kind")
    parser.add_argument("--split", default="test", help="synthetic split (rules were set on train)")
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA, help="the shapeassembly data folder")
    parser.add_argument("--real-per-category", type=int, default=300, help="real programs per category")
    parser.add_argument("--no-append", action="store_true", help="print only, do not append to RESULTS.md")
    args = parser.parse_args()
    start = time.perf_counter()
    table = (f"Synthetic only (no real program has known labels): synthetic {args.split}-split shapes in the "
             "executor's output form, labelled back.\n\n" + synthetic_tables(args.synth, args.stride, args.split))
    table += ("\n\nReal programs: level-1 labels given (no ground truth). 'over the tree limits': shapes "
              "refused for a node with more than 10 children (StructureNet's limit).\n\n"
              + real_table(args.data, args.real_per_category))
    table += f"\n\n{time.perf_counter() - start:.0f} s in all (machine shared with other jobs)."
    if args.no_append:
        print(table)
    else:
        append_result("ShapeAssembly labeller: synthetic accuracy and real label counts", None, table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
