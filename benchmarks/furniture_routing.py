"""Which category the pipeline takes a cloud for, and what it refuses, per data source.

``EditPipeline.segment`` with the bundled models: the furniture segmenter tells a chair from a
table or a cabinet (storage furniture), a chair goes on to the chair segmenter, and the recogniser
of the segmenter that made the parts, ``check_structure`` and the degenerate checks may refuse it.
Sources, none of them seen in training:
- real PartNet structures of the held-out test split of the ShapeAssembly import (``--sa``), as
  clouds sampled on their part boxes (``make_cloud``, the evaluation's randomisation, any yaw);
- the furniture world's meshes (``--furniture``, ``structedit synth --family furniture``; its test
  split), clouds from their ``<cat>_geo`` point sets: other part shapes (cylinders, discs, curved
  panels, wheels) and other structures than the training's;
- chair, stool and sofa meshes built here (``real_inputs.mesh_furniture``) and the real PartNet chair;
- what is not furniture (``real_inputs.non_furniture``): goal all refused.

``python benchmarks/furniture_routing.py [--sa /work/data/sa --furniture /work/data/furniture --per-category 30]``
"""
from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from real_inputs import mesh_furniture, non_furniture, real_chair  # noqa: E402
from results import append_result  # noqa: E402

CATEGORY = {"chair": "chair", "table": "table", "storagefurniture": "storage_furniture", "storage": "storage_furniture"}


def structurenet_clouds(root: str, per_category: int, seed: int, source: str, points: int = 4096,
                        full_yaw: bool = True) -> dict[str, list[tuple[str, np.ndarray]]]:
    """{category folder: [(true root label, (N, 3) cloud)]} of the test split, yaw U(-pi, pi) if ``full_yaw``."""
    import math

    from segmentation.clouds import CloudConfig
    from segmentation.evaluate import pick_entries
    from segmentation.geo_clouds import dataset_cloud
    from segmentation.label_space import load_split

    dataset = load_split(root, "test")
    cfg = CloudConfig(n_points=points, yaw_max=math.pi if full_yaw else CloudConfig().yaw_max)
    out: dict[str, list] = {}
    for i, (kind, shape_id) in enumerate(pick_entries(dataset, per_category * len(dataset.kinds), seed)):
        shape, cloud = dataset_cloud(dataset, kind, shape_id, np.random.default_rng([seed, i]), cfg, source)
        out.setdefault(kind, []).append((shape.root.label, cloud.points.astype(np.float64)))
    return out


def held_out_structures(sa: str, furniture: str, per_category: int, seed: int) -> dict[str, list[np.ndarray]]:
    """{"real PartNet structures (box parts): <category>" | "furniture world (part point sets): <category>":
    [(N, 3) clouds]} of the test splits of the ShapeAssembly import ``sa`` and the furniture world
    ``furniture`` (each skipped when its folder is not here), at any yaw."""
    out: dict[str, list[np.ndarray]] = {}
    for name, root, source in (("real PartNet structures (box parts)", sa, "boxes"),
                               ("furniture world (part point sets)", furniture, "geo")):
        if Path(root).is_dir():
            for kind, clouds in structurenet_clouds(root, per_category, seed, source).items():
                out[f"{name}: {CATEGORY.get(kind, kind)}"] = [c for _, c in clouds]
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sa", default="/work/data/sa", help="ShapeAssembly import (StructureNet folder)")
    p.add_argument("--furniture", default="/work/data/furniture", help="`structedit synth --family furniture` folder")
    p.add_argument("--per-category", type=int, default=30)
    p.add_argument("--meshes", type=int, default=12)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    import torch

    from pipeline import EditPipeline, NotFurnitureError

    torch.set_num_threads(1)
    warnings.simplefilter("ignore")
    pipe = EditPipeline.from_pretrained()

    def judge(points: np.ndarray) -> str:
        """The category the pipeline takes the cloud for, or "refused"."""
        try:
            return pipe.segment(points).shape.root.label
        except NotFurnitureError:
            return "refused"

    sources: dict[str, list[tuple[str, np.ndarray]]] = {}
    for name, root, source in (("real PartNet structure (box parts)", args.sa, "boxes"),
                               ("furniture-world mesh", args.furniture, "geo")):
        if Path(root).is_dir():
            for kind, clouds in structurenet_clouds(root, args.per_category, args.seed, source).items():
                sources[f"{name}: {CATEGORY.get(kind, kind)}"] = clouds
    for kind, clouds in mesh_furniture(args.meshes, args.seed).items():
        sources[kind] = [("chair", c) for c in clouds]
    sources.update({k: [("chair", c) for c in v] for k, v in real_chair().items()})
    rows = ["| source | clouds | taken for the right category | refused (goal 0) | taken for |", "|---|---|---|---|---|"]
    for name, clouds in sources.items():
        verdicts = [judge(points) for _, points in clouds]
        right = sum(v == truth for v, (truth, _) in zip(verdicts, clouds))
        counts = ", ".join(f"{v} {verdicts.count(v)}" for v in sorted(set(verdicts)))
        rows.append(f"| {name} | {len(clouds)} | {right} ({100 * right / len(clouds):.0f}%) | "
                    f"{verdicts.count('refused')} | {counts} |")
        print(rows[-1], flush=True)
    rows += ["", "| not furniture | refused (goal: yes) | taken for |", "|---|---|---|"]
    others = non_furniture(args.seed)
    refused = 0
    for name, points in others.items():
        verdict = judge(points)
        refused += verdict == "refused"
        rows.append(f"| {name} | {'yes' if verdict == 'refused' else '**no**'} | {verdict} |")
        print(rows[-1], flush=True)
    rows.append(f"\nNon-furniture refused: {refused} of {len(others)}. Clouds of 4,096 points (the meshes and the "
                "real chair: 10,000); the real structures' and the furniture world's clouds at any yaw about the up "
                "axis, with the evaluation's noise, outliers, density gradients and missing regions (box parts only).")
    append_result("Furniture routing: the category each cloud is taken for, and refusals", None, "\n".join(rows))


if __name__ == "__main__":
    main()
