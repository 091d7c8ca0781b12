"""How well the test clouds can be segmented at all: an oracle that knows the true part boxes.

python benchmarks/segmentation_ceiling.py --data /work/data/synth --limit 300
Samples exactly the clouds of ``structedit evaluate --task segment`` (same entries, seeds and
randomisation: ``segmentation.evaluate.randomised_clouds``) and gives every point the part whose true box
surface is nearest (``pipeline.backproject.nearest_leaf``, in the cloud's frame). Its semantic mIoU
and mAP@0.5 (every part predicted once, confidence 1) show how many points the noise, the rounded
and cylindrical part surfaces and the parts that touch or overlap put nearer another part's box
than their own. Appends a table to benchmarks/RESULTS.md.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from results import append_result  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", default="/work/data/synth")
    p.add_argument("--limit", type=int, default=300)
    p.add_argument("--points", type=int, default=4096)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()

    from pipeline.backproject import nearest_leaf
    from segmentation.clouds import leaf_classes, leaf_labels
    from segmentation.evaluate import pick_entries, randomised_clouds
    from segmentation.metrics import InstanceAP, SemanticIoU
    from structedit.datasets import SynthDataset

    dataset = SynthDataset(args.data, "test")
    classes = leaf_classes(dataset.taxonomy)
    sem_iou, inst_ap = SemanticIoU(len(classes)), InstanceAP(len(classes))
    for _, cloud, truth in randomised_clouds(dataset, pick_entries(dataset, args.limit, args.seed), args.points, args.seed):
        _, leaf_cls, part_idx = leaf_labels(truth)
        nearest = np.searchsorted(part_idx, nearest_leaf(truth, cloud.points))  # (N,) leaf index
        sem_iou.update(leaf_cls[nearest], cloud.semantic)
        gt_ids = np.unique(cloud.leaf[cloud.leaf >= 0])
        inst_ap.update(nearest[None] == gt_ids[:, None], leaf_cls[gt_ids], np.ones(len(gt_ids)),
                       cloud.leaf[None] == gt_ids[:, None], leaf_cls[gt_ids], cloud.semantic == 0)
    rows = ["| metric | nearest true box |", "|---|---|",
            f"| semantic mIoU | {sem_iou.miou():.4f} |", f"| mAP@0.5 | {inst_ap.map():.4f} |",
            "", "| leaf class | IoU | AP@0.5 |", "|---|---|---|"]
    rows += [f"| {c.rsplit('/', 1)[-1]} | {iou:.4f} | {ap:.4f} |"
             for c, iou, ap in zip(classes, sem_iou.per_class(), inst_ap.per_class())]
    note = (f"\n{args.limit} test shapes of {args.data} (the clouds of `structedit evaluate --task segment`, "
            f"{args.points} points, seed {args.seed}); each point takes the part whose true box surface is nearest.")
    append_result("Segmentation ceiling: nearest true part box", None, "\n".join(rows) + "\n" + note)


if __name__ == "__main__":
    main()
