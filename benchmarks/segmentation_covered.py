"""Covered surface in the test clouds: how much of the segmenter's error it made before it was left out.

python benchmarks/segmentation_covered.py --data /work/data/synth --limit 300 [--model PATH]
Until 2026-12-16 the clouds also sampled surface that another part covers: a leg's top face glued
under the seat and the patch of the seat's face under it, the same spot twice with two labels, and
nothing a scan sees. This samples the test clouds of ``structedit evaluate --task segment`` that way
(``CloudConfig.keep_covered``: the same random streams, so exactly that protocol's clouds) and
reports the share of points on covered surface, the error rates of the segmenter and of the
nearest-true-surface oracle (``segmentation_ceiling.py``'s, its surface sampled with the covered
parts, as those clouds were) on them and on the rest, and the segmenter's mIoU with and without them.
Appends a table to benchmarks/RESULTS.md.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from results import append_result  # noqa: E402
from segmentation_testset import nearest_surface_leaf, test_cloud_parser  # noqa: E402


def main() -> None:
    args = test_cloud_parser(__doc__.splitlines()[0], limit=300).parse_args()
    import torch

    from segmentation.clouds import leaf_classes, leaf_labels
    from segmentation.evaluate import pick_entries, randomised_clouds
    from segmentation.metrics import SemanticIoU
    from segmentation.segmenter import PartSegmenter
    from structedit.datasets import SynthDataset

    torch.set_num_threads(1)
    dataset = SynthDataset(args.data, "test")
    classes = leaf_classes(dataset.taxonomy)
    class_of_sem = {dataset.taxonomy.id(p): c + 1 for c, p in enumerate(classes)}
    segmenter = PartSegmenter.from_pretrained(args.model)
    every, uncovered_only = SemanticIoU(len(classes)), SemanticIoU(len(classes))
    counts = np.zeros((2, 3), dtype=np.int64)  # rows: covered, not covered; columns: points, network wrong, oracle wrong
    rng = np.random.default_rng(args.seed)
    clouds = randomised_clouds(dataset, pick_entries(dataset, args.limit, args.seed), args.points, args.seed,
                               keep_covered=True)
    for i, (_, cloud, truth) in enumerate(clouds):
        pred = np.array([class_of_sem[s] for s in segmenter.segment(cloud.points, seed=i).semantic])
        _, leaf_cls, _ = leaf_labels(truth)
        oracle = leaf_cls[nearest_surface_leaf(cloud, truth, rng, with_covered=True)]
        every.update(pred, cloud.semantic)
        uncovered_only.update(pred, np.where(cloud.covered, 0, cloud.semantic))
        labelled = cloud.semantic > 0
        for row, sel in enumerate((cloud.covered & labelled, ~cloud.covered & labelled)):
            counts[row] += [sel.sum(), (pred[sel] != cloud.semantic[sel]).sum(), (oracle[sel] != cloud.semantic[sel]).sum()]
    share = counts[0, 0] / counts[:, 0].sum()
    rows = ["| points (labelled) | count | share | segmenter wrong | oracle wrong |", "|---|---|---|---|---|"]
    rows += [f"| {name} | {c[0]:,} | {c[0] / counts[:, 0].sum():.2%} | {c[1] / c[0]:.1%} | {c[2] / c[0]:.1%} |"
             for name, c in zip(("on covered surface", "the rest"), counts)]
    rows += ["", "| segmenter | value |", "|---|---|",
             f"| share of its wrong labels that are on covered surface | {counts[0, 1] / counts[:, 1].sum():.1%} |",
             f"| semantic mIoU, every point | {every.miou():.4f} |",
             f"| semantic mIoU, covered points ignored | {uncovered_only.miou():.4f} |"]
    note = (f"\n{args.limit} test shapes of {args.data}, {args.points}-point clouds sampled as before 2026-12-16 "
            f"(covered surface kept, {share:.2%} of the points); model: {args.model or 'bundled'}.")
    append_result("Segmentation: covered surface in the clouds of the earlier protocol", None, "\n".join(rows) + "\n" + note)


if __name__ == "__main__":
    main()
