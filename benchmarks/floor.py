"""A floor under a scanned piece of furniture (``segmentation.floor``): found, and what it does to
the segmentation, per data source and category.

Each furniture cloud (y up) gets a floor: a disc under it (radius 0.8-1.5x its footprint's half
diagonal), at the cloud's own density (``pipeline.backproject.surface_density``), with scan noise
(0.3 spacings) and tilted 0-1 degrees (seeded). Reported: the share of the floor's points found,
the share of the furniture's points taken with it, clouds without a floor in which a floor was
found (goal 0; also with the clean cloud stood on each of the other five axes, as a file read with
the wrong up axis holds it), and the share of the furniture's points whose part has the label it has in the
pipeline's segmentation of the clean cloud: in the floored cloud's with the floor left out (the
default) and kept (``keep_floor``, the pipeline before 2026-12-24), and, for the noise of the
segmentation itself, in the clean cloud's with its points in another order (another subsample
seen by the network). Sources, none seen in training: real PartNet
structures of the ShapeAssembly import's test split (box-part clouds), the furniture world's test
split (part point sets) and its test shapes rebuilt as meshes, chair, stool and sofa meshes built
here, the real PartNet chair.

``python benchmarks/floor.py [--per-category 10]``
"""
from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from edit_clouds import input_point_paths  # noqa: E402
from furniture_routing import CATEGORY, held_out_structures  # noqa: E402
from real_inputs import furniture_world_meshes, mesh_furniture, real_chair, source_options  # noqa: E402
from results import append_result, interval  # noqa: E402


def with_floor(points: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A floor disc (M, 3) under ``points`` (N, 3, y up): see the module docstring."""
    from pipeline.backproject import point_spacing, surface_density

    spacing = point_spacing(points)
    lo, hi = points.min(axis=0), points.max(axis=0)
    radius = rng.uniform(0.8, 1.5) * 0.5 * np.hypot(hi[0] - lo[0], hi[2] - lo[2])
    count = int(np.pi * radius ** 2 * surface_density(points, spacing))
    angle, r = rng.uniform(0, 2 * np.pi, count), radius * np.sqrt(rng.random(count))
    x, z = r * np.cos(angle), r * np.sin(angle)
    tilt, towards = np.radians(rng.uniform(0, 1)), rng.uniform(0, 2 * np.pi)
    y = lo[1] + np.tan(tilt) * (x * np.cos(towards) + z * np.sin(towards)) + rng.normal(scale=0.3 * spacing, size=count)
    return np.stack([x + (lo[0] + hi[0]) / 2, y, z + (lo[2] + hi[2]) / 2], axis=1)


def point_labels(pipe, cloud: np.ndarray, seed: int) -> np.ndarray:
    """(N,) the label path of each point's part in ``pipe``'s segmentation of ``cloud`` (N, 3); ""
    for the points left out (a floor, strays)."""
    return input_point_paths(pipe.segment(cloud, seed), len(cloud))


def main() -> None:
    args = source_options(__doc__.splitlines()[0]).parse_args()
    import torch

    from pipeline import EditPipeline
    from segmentation.floor import floor_mask
    from segmentation.orientation import UP_AXES, up_matrix

    torch.set_num_threads(1)
    warnings.simplefilter("ignore")
    sources: dict[str, list[np.ndarray]] = {}
    sources.update(held_out_structures(args.sa, args.furniture, args.per_category, args.seed))
    for category, clouds in furniture_world_meshes(args.per_category // 2, sources=300).items():
        sources[f"furniture world, rebuilt meshes: {CATEGORY.get(category, category)}"] = clouds
    sources.update(mesh_furniture(args.meshes, args.seed))
    sources.update(real_chair())
    left_out = EditPipeline.from_pretrained(force=True)
    kept = EditPipeline.from_pretrained(force=True, keep_floor=True)
    rng = np.random.default_rng(args.seed)
    rows = ["| source | clouds | floor points found [95% interval] | furniture points taken with it | clean clouds with "
            "a floor found: upright / stood on the other five axes | furniture points labelled as in the clean cloud: the clean cloud in another order | with the "
            "floor left out | with the floor kept |", "|---|---|---|---|---|---|---|---|"]
    for name, clouds in sources.items():
        found, taken, false, lying, again, same_out, same_kept = [], [], 0, 0, [], [], []
        for points in clouds:
            floor = with_floor(points, rng)
            cloud = np.concatenate([points, floor])
            mask = floor_mask(cloud)
            found.append(mask[len(points):].mean())
            taken.append(mask[:len(points)].mean())
            false += bool(floor_mask(points).any())
            lying += sum(bool(floor_mask(points @ up_matrix(axis)).any()) for axis in UP_AXES if axis != "y")
            clean = point_labels(left_out, points, 0)
            order = rng.permutation(len(points))  # the same cloud, another subsample seen by the network
            again.append(np.mean(point_labels(left_out, points[order], 0)[np.argsort(order)] == clean))
            same_out.append(np.mean(point_labels(left_out, cloud, 0)[:len(points)] == clean))
            same_kept.append(np.mean(point_labels(kept, cloud, 0)[:len(points)] == clean))
        rows.append(f"| {name} | {len(clouds)} | {interval(found, digits=3)} | {interval(taken, digits=3)} | "
                    f"{false} / {lying} | {interval(again)} | {interval(same_out)} | {interval(same_kept)} |")
        print(rows[-1], flush=True)
    append_result("Floor under the furniture: found, and the segmentation with it left out or kept", None,
                  "\n".join(rows) + "\n\nEach cloud y up with a floor disc added (module docstring of "
                  "`benchmarks/floor.py`); the segmentation is `EditPipeline.segment` with the bundled models "
                  "(`force`); intervals: bootstrap over the clouds.")


if __name__ == "__main__":
    main()
