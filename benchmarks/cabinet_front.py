"""Which side of a cabinet faces the front: the network's certainty against the front model, on
held-out clouds, and what the choice is worth in part labels.

For each held-out storage cloud (``--sa`` real PartNet structures on their part boxes, ``--furniture``
the furniture world's part point sets; 4,096 points, the evaluation's randomisation, turned within
+-45 degrees), the two footprint-aligned turns with the long side to the front that the yaw search
weighs against each other when it knows the cabinet is one: the true front and its half turn. For
each: the segmentation at that turn (``segment(yaw=..., category="storage_furniture")``) and the
share of points whose recovered part has their true label. Rows: the front found and the parts'
accuracy when the network's certainty (``yaw_scores``) picks, when the front model
(``segmentation.front``) does, and at the true front (the ceiling); bootstrap 95% intervals over
clouds. Only clouds whose long side is the front (oblong footprints, as ``find_yaw`` has them).

``python benchmarks/cabinet_front.py [--model furniture_segmenter] [--front PATH]``: ``--front`` takes
the front model from another checkpoint (default: the segmenter's own).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from results import append_result, interval  # noqa: E402

CATEGORY = "storage_furniture"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sa", default="/work/data/sa")
    p.add_argument("--furniture", default="/work/data/furniture")
    p.add_argument("--model", default="furniture_segmenter")
    p.add_argument("--front", default=None, help="a checkpoint whose front model to use (default: the model's)")
    p.add_argument("--limit", type=int, default=200, help="held-out clouds per source at most")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    import torch

    from segmentation import PartSegmenter
    from segmentation.clouds import normalize_points
    from segmentation.evaluate import part_classes, randomised_clouds
    from segmentation.front import subsample, true_front
    from segmentation.label_space import load_split
    from segmentation.orientation import yaw_matrix
    from segmentation.segmenter import OBLONG

    torch.set_num_threads(1)
    segmenter = PartSegmenter.from_pretrained(args.model)
    front = PartSegmenter.from_pretrained(args.front).front if args.front else segmenter.front
    if front is None or CATEGORY not in front:
        sys.exit(f"{args.front or args.model} has no front model of {CATEGORY}")
    space = segmenter.label_space
    index = {c: k + 1 for k, c in enumerate(space.classes)}
    rows = ["| source | clouds | chosen by | front found | parts' accuracy |", "|---|---|---|---|---|"]
    for name, root, source in (("real PartNet structures (box parts)", args.sa, "boxes"),
                               ("furniture world (part meshes' point sets)", args.furniture, "geo")):
        data = load_split(root, "test")
        kind = next(k for k in data.kinds if data.load(k, data.ids(k)[0]).root.label == CATEGORY)
        ids = list(np.random.default_rng(args.seed).permutation(data.ids(kind))[:args.limit])
        by_certainty, by_front, accuracy = [], [], []  # per cloud: picks the true front?, (2,) accuracy
        clouds = randomised_clouds(data, [(kind, i) for i in ids], 4096, args.seed, source=source)
        for i, (_, cloud, truth) in enumerate(clouds):
            points = cloud.points
            yaws, right = true_front(points, cloud.transform.yaw)
            extent = np.ptp(points @ yaw_matrix(yaws[right]).T, axis=0)
            if extent[0] < OBLONG * extent[2]:
                continue  # not long side to the front: the search weighs other turns
            pair = yaws[[right, (right + 2) % 4]]
            certainty, _ = segmenter.yaw_scores(points[segmenter._search_subsample(len(points), i)], pair)
            seen = subsample(points, i)
            frames = [normalize_points(seen @ yaw_matrix(y).T)[0] for y in pair]
            by_certainty.append(certainty[0] >= certainty[1])
            by_front.append(front.margin(CATEGORY, *frames) >= 0)
            truth_class = space.shape_classes(truth)
            semantic = np.where(cloud.leaf >= 0, truth_class[cloud.leaf.clip(0)], 0)
            scores = []
            for yaw in pair:
                result = segmenter.segment(points, seed=i, yaw=yaw, category=CATEGORY)
                scores.append(float((part_classes(result, index) == semantic)[semantic > 0].mean()))
            accuracy.append(scores)
        accuracy = np.array(accuracy)
        for label, picks in (("the network's certainty", by_certainty), ("the front model", by_front),
                             ("the true front (ceiling)", [True] * len(accuracy))):
            picks = np.array(picks)
            chosen = np.where(picks, accuracy[:, 0], accuracy[:, 1])
            rows.append(f"| {name} | {len(accuracy)} | {label} | {interval(picks, args.seed, 3)} | "
                        f"{interval(chosen, args.seed, 3)} |")
            print(rows[-1], flush=True)
    note = (f"\nHeld-out storage clouds whose long side is the front (footprint at least {OBLONG} times as wide as "
            f"deep); 4,096 points, the evaluation's randomisation; segmenter {args.model}, front model "
            f"{args.front or args.model}. Parts' accuracy: points whose recovered part has their true label, at the "
            f"turn each rule picks (mean [bootstrap 95% interval] over clouds).")
    append_result("Cabinet front: the network's certainty against the front model", None, "\n".join(rows) + note)


if __name__ == "__main__":
    main()
