"""Choose segmenter settings on validation clouds: fresh randomised clouds of TRAIN-split shapes.

python benchmarks/segmentation_validation.py --data /work/data/synth --models A.pt B.pt --passes 2 4 [--min-points 2 3]
Appends one row per (model, pass count, minimum part size) to benchmarks/RESULTS.md: mIoU with and without the
checkpoint's calibration offsets, mAP@0.5, struct_distance, and with several categories (a StructureNet
folder: ``--data /work/data/sa --models furniture_segmenter``) one row per category too. The clouds are drawn from other random
streams than ``segmentation.calibrate``'s (entries seed 456, cloud seed 777), so neither the test
split nor the calibration's clouds take part in a choice. These are not test results.
"""
from __future__ import annotations

import argparse
import itertools
import sys
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from results import append_result  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", default="/work/data/synth")
    p.add_argument("--models", nargs="+", default=["segmenter"], help="checkpoints (default: the bundled one)")
    p.add_argument("--passes", type=int, nargs="+", default=[4])
    p.add_argument("--min-points", type=int, nargs="+", default=[None], help="subsampled points of a part")
    p.add_argument("--fragment-points", type=int, nargs="+", default=[None],
                   help="largest splinter (per 2,048 subsampled points) that joins a touching instance of its label "
                        "(0: none; default: the segmenter's rules, PartRules)")
    p.add_argument("--split-share", type=float, nargs="+", default=[None],
                   help="share of a mask above which its points of another class split off")
    p.add_argument("--link", type=float, nargs="+", default=[None], help="link distance in subsample spacings")
    p.add_argument("--clouds", type=int, default=150)
    p.add_argument("--points", type=int, default=4096)
    p.add_argument("--points-from", choices=("boxes", "geo", "auto"), default="boxes",
                   help="sample the clouds on the part boxes or on a StructureNet folder's <cat>_geo point sets")
    args = p.parse_args()
    import torch

    from segmentation.evaluate import evaluate_segmenter, pick_entries
    from segmentation.label_space import load_split
    from segmentation.segmenter import PartSegmenter

    torch.set_num_threads(1)
    dataset = load_split(args.data, "train")
    entries = pick_entries(dataset, args.clouds, 456)
    rows = ["| model | category | passes | min points | fragment points | split share | link | mIoU | mIoU uncalibrated "
            "| parts' accuracy | mAP@0.5 | struct_distance |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for model, passes, min_points, fragment, share, link in itertools.product(
            args.models, args.passes, args.min_points, args.fragment_points, args.split_share, args.link):
        segmenter = PartSegmenter.from_pretrained(model)
        segmenter.passes, segmenter.min_points = passes, min_points or segmenter.min_points
        given = {"fragment_points": fragment, "split_share": share, "link": link}
        segmenter.rules = replace(segmenter.rules, **{k: v for k, v in given.items() if v is not None})
        rules = segmenter.rules
        r = evaluate_segmenter(segmenter, dataset, entries, args.points, 777, progress=False, source=args.points_from)
        categories = segmenter.label_space.categories
        for name, v in [("all", r)] + ([(c, r[c]) for c in categories if c in r] if len(categories) > 1 else []):
            raw = f"{r['miou_uncalibrated']:.4f}" if name == "all" else "-"
            rows.append(f"| {model} | {name} | {passes} | {segmenter.min_points} | {rules.fragment_points} "
                        f"| {rules.split_share} | {rules.link} | {v['miou']:.4f} | {raw} "
                        f"| {v['part_accuracy']:.4f} | {v['map']:.4f} | {v['st']:.4f} |")
            print(rows[-1], flush=True)
    note = (f"\n{args.clouds} train-split shapes of {args.data} (round-robin over the kinds, seed 456; clouds from "
            f"{args.points_from}), {args.points}-point clouds from the random streams (777, i), the yaw searched: "
            "validation, not test results.")
    append_result("Segmenter: validation clouds (train-split shapes)", None, "\n".join(rows) + "\n" + note)


if __name__ == "__main__":
    main()
