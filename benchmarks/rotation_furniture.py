"""Rotation invariance on the furniture path: chairs, tables and cabinets under turns and another up axis.

``EditPipeline.segment`` with the bundled models (the furniture segmenter names the category; a
chair goes on to the chair segmenter), ``force`` on so that every copy is segmented. For each test
cloud the label path of every point's leaf (``category/.../leaf``: the category is part of it) is
compared with the same point's in
- copies turned 90, 180 and 270 degrees about the up axis (goal: agreement >= 0.90);
- a copy stored with z up and turned by a random yaw about z, read with ``up="z"`` (goal >= 0.95);
and the share of copies given the same category as the cloud itself. Sources, none seen in
training: the furniture world's test split (clouds from its part meshes, ``--furniture``) and the
held-out real PartNet structures of the ShapeAssembly import (box parts, ``--sa``), each cloud at a
random yaw. Nothing is fitted or tuned here.

``python benchmarks/rotation_furniture.py [--per-category 8 --sa /work/data/sa --furniture /work/data/furniture]``
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from edit_clouds import input_point_paths  # noqa: E402
from furniture_routing import structurenet_clouds  # noqa: E402
from results import append_result  # noqa: E402


def point_labels(pipeline, points: np.ndarray, up: str = "y") -> tuple[str, np.ndarray]:
    """(category, (N,) label path of each point's leaf) of the pipeline's segmentation."""
    segmented = pipeline.segment(points, up=up)
    return segmented.shape.root.label, input_point_paths(segmented, len(points))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sa", default="/work/data/sa", help="ShapeAssembly import (StructureNet folder)")
    p.add_argument("--furniture", default="/work/data/furniture", help="`structedit synth --family furniture` folder")
    p.add_argument("--per-category", type=int, default=8)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    import torch

    from pipeline import EditPipeline
    from segmentation.orientation import up_matrix, yaw_matrix

    torch.set_num_threads(1)
    pipeline = EditPipeline.from_pretrained(force=True)
    rng = np.random.default_rng(args.seed)
    turn_z = up_matrix("z")
    rows = []
    for source, root, how in (("furniture world (part meshes)", args.furniture, "geo"),
                              ("real PartNet structures (box parts)", args.sa, "boxes")):
        for kind, items in structurenet_clouds(root, args.per_category, args.seed, how).items():
            turned, zup, same_category = [], [], []
            for _, points in items:
                category, base = point_labels(pipeline, points)
                for k in (1, 2, 3):
                    other, labels = point_labels(pipeline, points @ yaw_matrix(k * np.pi / 2).T)
                    turned.append(float((labels == base).mean()))
                    same_category.append(other == category)
                stored = points @ yaw_matrix(rng.uniform(0, 2 * np.pi)).T @ turn_z  # z up, any yaw about z
                other, labels = point_labels(pipeline, stored, up="z")
                zup.append(float((labels == base).mean()))
                same_category.append(other == category)
            rows.append((source, items[0][0], len(items), np.mean(turned), np.mean(np.array(turned) < 0.9),
                         np.mean(zup), np.mean(same_category)))
            print(rows[-1], flush=True)
    weights = [r[2] for r in rows]
    table = ["| source | category | clouds | turns 90/180/270 | share of turns < 0.9 | z-up copy, up z | "
             "same category |", "|---|---|---|---|---|---|---|"]
    table += [f"| {s} | {c} | {n} | {a:.3f} | {low:.2f} | {z:.3f} | {same:.2f} |" for s, c, n, a, low, z, same in rows]
    table.append(f"\nMean over all clouds: turns {np.average([r[3] for r in rows], weights=weights):.3f} "
                 f"(goal >= 0.90), z-up copies {np.average([r[5] for r in rows], weights=weights):.3f} (goal >= 0.95). "
                 "Agreement: the share of points whose leaf has the same label path (category included) in the "
                 "copy as in the cloud; `EditPipeline.segment` with the bundled models, `force` on; 4,096-point "
                 "clouds of the test splits at a random yaw.")
    append_result("Rotation invariance on the furniture path (chairs, tables, cabinets)", None, "\n".join(table))


if __name__ == "__main__":
    main()
