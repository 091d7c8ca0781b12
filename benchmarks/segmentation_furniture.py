"""Segmentation of chairs, tables and cabinets at PartNet's fine level, per category and data source.

The furniture segmenter (``furniture_segmenter``) on held-out clouds of three sources it never saw:
- real PartNet structures: the test split of the ShapeAssembly import (``--sa``), clouds sampled on
  the part boxes with the evaluation's randomisation (what it was trained on, other shapes);
- the furniture world (``--furniture``, ``structedit synth --family furniture``): its test split,
  clouds from the part meshes' points (``--points-from geo``): other part shapes, and labels the
  import never has (casters, headrests, glass tops, ...: 16% / 13% / 7% of the chair / table /
  storage nodes), which count as errors.
- the furniture world rebuilt as meshes (``--meshes``, ``real_inputs.furniture_world_labelled``):
  the same set's held-out shapes from the generator, points sampled uniformly on their leaves'
  meshes as from a user's mesh file (the ``<cat>_geo`` sets hold 1,000 points per part, so their
  clouds repeat a large part's points), no noise.
Per category: the share of clouds taken for the right category, PartNet's semantic mIoU (over the category's classes), point accuracy and
mAP@0.5 on its points, geo / struct distance of the recovered tree (clouds taken for the right
category). ``--yaw search`` (default) finds each cloud's front as ``segment`` does.

``python benchmarks/segmentation_furniture.py [--sa /work/data/sa --furniture /work/data/furniture --limit 90]``
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from results import append_result, interval  # noqa: E402

SCORES = ("miou", "accuracy", "part_miou", "part_accuracy", "map")  # the columns after the category's


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sa", default="/work/data/sa")
    p.add_argument("--furniture", default="/work/data/furniture")
    p.add_argument("--model", default="furniture_segmenter")
    p.add_argument("--limit", type=int, default=90, help="test clouds per source (round-robin over the categories)")
    p.add_argument("--points", type=int, default=4096)
    p.add_argument("--yaw", choices=("search", "given"), default="search")
    p.add_argument("--meshes", type=int, default=20, help="rebuilt furniture-world meshes per category (0: none)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    import torch

    from real_inputs import furniture_world_labelled
    from segmentation.evaluate import evaluate_clouds, evaluate_segmenter, pick_entries
    from segmentation.label_space import load_split
    from segmentation.segmenter import PartSegmenter

    torch.set_num_threads(1)
    segmenter = PartSegmenter.from_pretrained(args.model)
    search = args.yaw == "search"

    def folder_results(root: str, source: str) -> dict:
        dataset = load_split(root, "test")
        return evaluate_segmenter(segmenter, dataset, pick_entries(dataset, args.limit, args.seed), args.points,
                                  args.seed, progress=False, search_yaw=search, source=source)

    def mesh_results() -> dict:
        clouds = furniture_world_labelled(args.meshes, args.points)
        return evaluate_clouds(segmenter, clouds, len(clouds), progress=False, search_yaw=search)

    sources = [("real PartNet structures (box parts)", lambda: folder_results(args.sa, "boxes")),
               ("furniture world (part meshes' point sets)", lambda: folder_results(args.furniture, "geo"))]
    if args.meshes:
        sources.append(("furniture world, rebuilt meshes", mesh_results))
    def score(v: dict, key: str) -> str:
        """A score's cell: "mean [bootstrap 95% interval]" where the evaluation gives one."""
        ci = v.get(f"{key}_ci")
        return f"{v[key]:.3f}" + (f" [{ci[0]:.3f}, {ci[1]:.3f}]" if ci else "")

    rows = ["| source | category | clouds | right category | mIoU | point accuracy | parts' mIoU | parts' accuracy "
            "| mAP@0.5 | geo | st |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, evaluate in sources:
        r = evaluate()
        for category in segmenter.label_space.categories:
            v = r[category]
            cells = [f"{v['category_accuracy']:.2f}", *(score(v, k) for k in SCORES),
                     "-" if v["geo"] is None else f"{v['geo']:.3f}",
                     "-" if v["st"] is None else interval(v["st_per_cloud"], args.seed, 3)]
            rows.append(f"| {name} | {category} | {v['n']} | " + " | ".join(cells) + " |")
            print(rows[-1], flush=True)
        rows.append(f"| {name} | all | {r['n']} | {r['category_accuracy']:.2f} | "
                    + " | ".join(score(r, k) for k in SCORES) + " | "
                    f"{r['geo']:.3f} | {score(r, 'st')} |")
    note = (f"\n{args.points}-point clouds, the evaluation's randomisation (noise, outliers; box-part clouds also "
            f"density gradients and missing regions; rebuilt meshes: none, {args.meshes} per category), yaw {args.yaw} "
            f"(clouds turned within +-45 degrees); "
            f"model: {args.model}. A category's mIoU averages its own classes (PartNet's per-category mIoU); 'all' "
            f"averages every class with a union. mIoU and point accuracy: the semantic head's labels (PartNet's "
            f"semantic segmentation); parts': the label of the recovered part each point belongs to; mIoU and mAP: [bootstrap 95% "
            f"interval] over the clouds (each draw's mIoU from its summed intersections and unions, its mAP from "
            f"its precision/recall curves); st: mean [bootstrap "
            f"95% interval] over the clouds taken for the right category. Goals (issue 20, on furniture-world clouds): mIoU >= 0.90, mAP >= 0.85, st <= 0.15.")
    append_result("Segmentation: furniture (chairs, tables, storage) at PartNet's fine level", None, "\n".join(rows) + note)


if __name__ == "__main__":
    main()
