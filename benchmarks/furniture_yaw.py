"""The furniture segmenter's yaw search: per-point label accuracy with the true yaw, the generic
search and the search with the wide-category prior (``LabelSpace.wide``), per category.

Clouds of TRAIN-split shapes of the ShapeAssembly import (the prior was chosen on them: this is a
tuning measure, not a test result), drawn from random streams the training never used (seed 99),
turned within +-45 degrees as the evaluation's clouds are:
- *true yaw*: ``segment(yaw=0)``, the cloud as the network saw its training clouds;
- *generic search*: ``find_yaw`` without a category (mirror symmetry, then the network's certainty);
- *with the prior*: ``classify`` then ``segment`` from its yaw and category, as ``EditPipeline`` does.

``python benchmarks/furniture_yaw.py [--sa /work/data/sa --per-category 25]``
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
    p.add_argument("--sa", default="/work/data/sa")
    p.add_argument("--model", default="furniture_segmenter")
    p.add_argument("--per-category", type=int, default=25)
    p.add_argument("--seed", type=int, default=99)
    args = p.parse_args()
    import torch

    from segmentation import PartSegmenter
    from segmentation.evaluate import randomised_clouds
    from segmentation.label_space import load_split

    torch.set_num_threads(1)
    data = load_split(args.sa, "train")
    segmenter = PartSegmenter.from_pretrained(args.model)
    segmenter.passes = 1
    space = segmenter.label_space
    rows = ["| category | clouds | true yaw | generic search | with the prior |", "|---|---|---|---|---|"]
    for kind in data.kinds:
        entries = [(kind, i) for i in data.ids(kind)[-args.per_category:]]
        accuracy = {"true": [], "generic": [], "prior": []}
        for i, (_, cloud, truth) in enumerate(randomised_clouds(data, entries, 4096, args.seed)):
            truth_class = np.where(cloud.leaf >= 0, space.shape_classes(truth)[cloud.leaf.clip(0)], 0)
            category, yaw = segmenter.classify(cloud.points, seed=i)
            results = {"true": segmenter.segment(cloud.points, seed=i, yaw=0.0),
                       "generic": segmenter.segment(cloud.points, seed=i),
                       "prior": segmenter.segment(cloud.points, seed=i, yaw=yaw, category=category)}
            for mode, r in results.items():
                predicted = segmenter.calibrated_classes(r.semantic_prob) + 1
                accuracy[mode].append(float((predicted == truth_class)[truth_class > 0].mean()))
        rows.append(f"| {truth.root.label} | {len(entries)} | " + " | ".join(f"{np.mean(v):.3f}" for v in accuracy.values())
                    + " |")
        print(rows[-1], flush=True)
    note = (f"\nPer-point label accuracy (points of a part), 4,096-point clouds of the last {args.per_category} train "
            f"shapes per category, random streams (seed {args.seed}, i); wide categories: "
            f"{', '.join(sorted(space.wide)) or 'none'}; model: {args.model}.")
    append_result("Furniture segmenter: the yaw search and the wide-category prior (train split, tuning)", None,
                  "\n".join(rows) + note)


if __name__ == "__main__":
    main()
