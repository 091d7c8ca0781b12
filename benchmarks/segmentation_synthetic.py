"""Segmentation on held-out synthetic test clouds: mIoU, mAP@0.5, geo and struct distance of the tree.

python benchmarks/segmentation_synthetic.py --data /work/data/synth --limit 150 [--model PATH]
Appends a table to benchmarks/RESULTS.md (targets: mIoU >= 0.95, mAP >= 0.90, st <= 0.10).
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from results import append_result  # noqa: E402
from segmentation_testset import test_cloud_parser  # noqa: E402


def main() -> None:
    args = test_cloud_parser(__doc__.splitlines()[0], limit=150).parse_args()
    import torch

    from segmentation.evaluate import evaluate_segmenter, pick_entries
    from segmentation.segmenter import PartSegmenter
    from structedit.datasets import SynthDataset

    torch.set_num_threads(1)
    dataset = SynthDataset(args.data, "test")
    entries = pick_entries(dataset, args.limit, args.seed)
    r = evaluate_segmenter(PartSegmenter.from_pretrained(args.model), dataset, entries, args.points, args.seed)
    rows = ["| metric | value | target |", "|---|---|---|",
            f"| semantic mIoU | {r['miou']:.4f} | >= 0.95 |", f"| mAP@0.5 | {r['map']:.4f} | >= 0.90 |",
            f"| mean struct_distance | {r['st']:.4f} | <= 0.10 |", f"| mean geo_distance | {r['geo']:.4f} | |"]
    rows += ["", "| kind | shapes | geo | st |", "|---|---|---|---|"]
    rows += [f"| {k} | {v['n']} | {v['geo']:.4f} | {v['st']:.4f} |" for k, v in r["per_kind"].items()]
    rows += ["", "| leaf class | IoU | AP@0.5 |", "|---|---|---|"]
    fmt = lambda v: "-" if v is None else f"{v:.4f}"  # noqa: E731
    rows += [f"| {c} | {fmt(r['per_class_iou'][c])} | {fmt(r['per_class_ap'][c])} |" for c in r["per_class_iou"]]
    note = (f"\n{r['n']} test shapes (round-robin over chair/sofa/stool, seed {args.seed}) of {args.data}, "
            f"{args.points}-point clouds with the training randomisation; model: {args.model or 'bundled'}.")
    append_result("Segmentation: held-out synthetic test clouds", None, "\n".join(rows) + "\n" + note)


if __name__ == "__main__":
    main()
