"""How well the test clouds can be segmented at all: oracles that know the true parts.

python benchmarks/segmentation_ceiling.py --data /work/data/synth --limit 300
Samples exactly the clouds of ``structedit evaluate --task segment`` (same entries, seeds and
randomisation: ``segmentation.evaluate.randomised_clouds``) and gives every point the part

- whose true box surface is nearest (``pipeline.backproject.nearest_leaf``, in the cloud's frame):
  how many points the rounded and cylindrical part surfaces, the noise and the parts that touch or
  overlap put nearer another part's box than their own;
- whose true surface is nearest: the very surfaces the cloud was sampled from (each leaf's style
  and roundness, ``LabelledCloud.styles`` / ``roundness``) resampled noiseless and dense
  (``SURFACE_SAMPLES`` points, less those covered by another part, as in the clouds): close to the
  best a point-by-point classifier can do (the noise is isotropic; it ignores only the density and
  the missing regions); what it gets wrong is mostly where noise leaves a point near a junction
  truly ambiguous.

Semantic mIoU and mAP@0.5 (every part predicted once, confidence 1) per oracle. Appends a table
to benchmarks/RESULTS.md.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from results import append_result  # noqa: E402
from segmentation_testset import SURFACE_SAMPLES, nearest_surface_leaf, test_cloud_parser  # noqa: E402


def main() -> None:
    args = test_cloud_parser(__doc__.splitlines()[0], limit=300, model=False).parse_args()

    from pipeline.backproject import nearest_leaf
    from segmentation.clouds import leaf_classes, leaf_labels
    from segmentation.evaluate import pick_entries, randomised_clouds
    from segmentation.metrics import InstanceAP, SemanticIoU
    from structedit.datasets import SynthDataset

    dataset = SynthDataset(args.data, "test")
    classes = leaf_classes(dataset.taxonomy)
    oracles = ("box", "surface")
    sem_iou = {o: SemanticIoU(len(classes)) for o in oracles}
    inst_ap = {o: InstanceAP(len(classes)) for o in oracles}
    rng = np.random.default_rng(args.seed)
    for _, cloud, truth in randomised_clouds(dataset, pick_entries(dataset, args.limit, args.seed), args.points, args.seed):
        _, leaf_cls, part_idx = leaf_labels(truth)
        nearest = {"box": np.searchsorted(part_idx, nearest_leaf(truth, cloud.points)),  # (N,) leaf index
                   "surface": nearest_surface_leaf(cloud, truth, rng)}
        gt_ids = np.unique(cloud.leaf[cloud.leaf >= 0])
        for o in oracles:
            sem_iou[o].update(leaf_cls[nearest[o]], cloud.semantic)
            inst_ap[o].update(nearest[o][None] == gt_ids[:, None], leaf_cls[gt_ids], np.ones(len(gt_ids)),
                              cloud.leaf[None] == gt_ids[:, None], leaf_cls[gt_ids], cloud.semantic == 0)
    rows = ["| metric | nearest true box | nearest true surface |", "|---|---|---|",
            f"| semantic mIoU | {sem_iou['box'].miou():.4f} | {sem_iou['surface'].miou():.4f} |",
            f"| mAP@0.5 | {inst_ap['box'].map():.4f} | {inst_ap['surface'].map():.4f} |",
            "", "| leaf class | IoU box | AP@0.5 box | IoU surface | AP@0.5 surface |", "|---|---|---|---|---|"]
    per_class = [m[o].per_class() for o in oracles for m in (sem_iou, inst_ap)]
    rows += [f"| {c.rsplit('/', 1)[-1]} | " + " | ".join(f"{v[i]:.4f}" for v in per_class) + " |"
             for i, c in enumerate(classes)]
    note = (f"\n{args.limit} test shapes of {args.data} (the clouds of `structedit evaluate --task segment`, "
            f"{args.points} points, seed {args.seed}); each point takes the part whose true box surface, "
            f"or whose true surface ({SURFACE_SAMPLES:,} noiseless samples of it, less the covered ones), is nearest.")
    append_result("Segmentation ceiling: nearest true part box and nearest true surface", None, "\n".join(rows) + "\n" + note)


if __name__ == "__main__":
    main()
