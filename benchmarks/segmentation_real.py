"""Segmentation of the real labelled PartNet chair cloud (../shared/data/real/structurenet_example).

PartNet's fine labels are mapped to the segmenter's classes (``segmentation.partnet_labels``: the same
paths for the furniture segmenter, the synthetic leaf labels for the chair segmenter);
reports the semantic mIoU (PartNet's: classes in the truth or the prediction; and over the true
classes only), per-class IoU, the share of points whose recovered part (``point_part``, what the
edits move) carries their true label, and the recovered tree, for several subsample seeds. The files are read from the shared folder at run time, never copied.
python benchmarks/segmentation_real.py [--shared /work/shared] [--model PATH]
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
    p.add_argument("--shared", default=str(Path(__file__).resolve().parents[2] / "shared"))
    p.add_argument("--model", default=None)
    p.add_argument("--seeds", type=int, default=5)
    args = p.parse_args()
    import torch

    from segmentation.metrics import SemanticIoU
    from segmentation.partnet_labels import partnet_to_classes, read_partnet_semantics
    from segmentation.point_io import read_cloud
    from segmentation.segmenter import PartSegmenter

    torch.set_num_threads(1)
    folder = Path(args.shared) / "data" / "real" / "structurenet_example"
    points = read_cloud(folder / "example_pc.pts").points
    partnet = np.loadtxt(folder / "example_pc-sem.label", dtype=np.int64)
    segmenter = PartSegmenter.from_pretrained(args.model)
    gt = partnet_to_classes(partnet, read_partnet_semantics(folder / "semantics.txt"), segmenter.classes)
    per_seed, gt_only, total, trees, part_right = [], [], SemanticIoU(len(segmenter.classes)), [], []
    class_of = {c: k + 1 for k, c in enumerate(segmenter.classes)}
    present = np.unique(gt[gt > 0]) - 1
    for seed in range(args.seeds):
        result = segmenter.segment(points, seed=seed)
        pred = segmenter.calibrated_classes(result.semantic_prob) + 1
        one = SemanticIoU(len(segmenter.classes))
        one.update(pred, gt)
        total.update(pred, gt)
        per_seed.append(one.miou())
        gt_only.append(float(np.mean(one.per_class()[present])))
        part_class = np.array([class_of.get(path, 0) for path, _ in result.shape.walk()])  # pre-order node -> class
        part_right.append(float((part_class[result.point_part] == gt)[gt > 0].mean()))
        counts = {}
        for _, part in result.shape.walk():
            if part.is_leaf:
                counts[part.label] = counts.get(part.label, 0) + 1
        trees.append(", ".join(f"{v} {k}" for k, v in sorted(counts.items())))
    iou = total.per_class()
    rows = ["| metric | value |", "|---|---|",
            f"| mIoU (classes present, mean over {args.seeds} subsample seeds) | {np.mean(per_seed):.4f} |",
            f"| mIoU per seed | {', '.join(f'{v:.3f}' for v in per_seed)} |",
            f"| mIoU over the {len(present)} true classes only (mean over seeds) | {np.mean(gt_only):.4f} |",
            f"| points whose part has their true label (mean over seeds) | {np.mean(part_right):.4f} |"]
    rows += [f"| IoU {c.rsplit('/', 1)[-1]} | {v:.4f} |" for c, v in zip(segmenter.classes, iou) if np.isfinite(v)]
    rows += [f"| recovered leaves (seed 0) | {trees[0]} |"]
    truth = "3 back_surface_horizontal_bar, 2 back_frame_vertical_bar, 4 bar_stretcher, 4 leg, 5 seat parts (-> chair_seat)"
    note = (f"\n{len(points)} points ({folder}), PartNet pose: y up, back towards -z, as the synthetic family; "
            f"true leaves: {truth}; model: {args.model or 'bundled'}.")
    append_result("Segmentation: real PartNet chair cloud (example_pc)", None, "\n".join(rows) + "\n" + note)


if __name__ == "__main__":
    main()
