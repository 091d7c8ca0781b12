"""Single-view scans: what ``edit_pointcloud`` makes of the points one camera sees.

A depth camera or a phone scan taken from one side sees the surfaces facing it and none behind. Each
furniture cloud (y up) is seen from two cameras (seeded: any azimuth, elevation 5-40 degrees, 2.5-4
radii away); the points visible from each (hidden point removal, Katz, Tal and Basri 2007: the
points on the convex hull of the cloud flipped about a sphere around the camera) make a scan. Per
source: the share of scans refused (goal 0), taken for the right category, and the share of the
visible points whose part has the label it has in the pipeline's segmentation of the whole cloud
(against the segmentation's own noise: the whole cloud with its points in another order). The
training clouds never had this occlusion (missing regions of up to 8% and a cut side at most).
Sources, none seen in training: real PartNet structures of the ShapeAssembly import's test split
(box-part clouds), the furniture world's test split (part point sets), chair, stool and sofa meshes
built here, the real PartNet chair.

``python benchmarks/single_view.py [--per-category 10 --meshes 6]``
"""
from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from edit_clouds import input_point_paths  # noqa: E402
from furniture_routing import held_out_structures  # noqa: E402
from real_inputs import mesh_furniture, real_chair, source_options  # noqa: E402
from results import append_result, interval  # noqa: E402

VIEWS = 2
FLIP_EXPONENT = 3.5  # the flipping sphere's radius is 10^this times the farthest point's distance (Katz et al.)


def visible_from(points: np.ndarray, camera: np.ndarray) -> np.ndarray:
    """Indices of the points (N, 3) a camera at ``camera`` (3,) sees: hidden point removal."""
    from scipy.spatial import ConvexHull

    offset = points - camera
    distance = np.maximum(np.linalg.norm(offset, axis=1, keepdims=True), 1e-12)
    radius = distance.max() * 10 ** FLIP_EXPONENT
    flipped = offset + 2 * (radius - distance) * offset / distance
    hull = ConvexHull(np.vstack([flipped, np.zeros((1, 3))]))
    return np.setdiff1d(hull.vertices, [len(points)])


def cameras(points: np.ndarray, rng: np.random.Generator) -> list[np.ndarray]:
    """``VIEWS`` camera positions around an upright cloud (see the module docstring)."""
    centre = (points.max(axis=0) + points.min(axis=0)) / 2
    radius = float(np.linalg.norm(points - centre, axis=1).max())
    out = []
    for _ in range(VIEWS):
        azimuth, elevation = rng.uniform(0, 2 * np.pi), np.radians(rng.uniform(5, 40))
        direction = np.array([np.cos(elevation) * np.sin(azimuth), np.sin(elevation), np.cos(elevation) * np.cos(azimuth)])
        out.append(centre + rng.uniform(2.5, 4.0) * radius * direction)
    return out


def main() -> None:
    args = source_options(__doc__.splitlines()[0]).parse_args()
    import torch

    from pipeline import EditPipeline, NotFurnitureError

    torch.set_num_threads(1)
    warnings.simplefilter("ignore")
    pipe = EditPipeline.from_pretrained()

    def labels(points: np.ndarray) -> tuple[str, np.ndarray] | None:
        """(category, (N,) label path of each point's part), None when refused."""
        try:
            source = pipe.segment(points)
        except NotFurnitureError:
            return None
        return source.shape.root.label, input_point_paths(source, len(points))

    sources = held_out_structures(args.sa, args.furniture, args.per_category, args.seed)
    sources.update(mesh_furniture(args.meshes, args.seed))
    sources.update(real_chair())
    rows = ["| source | clouds | scans | visible points | scans refused (goal 0) | right category: whole cloud / scans | "
            "visible points labelled as in the whole cloud [95% interval] | the whole cloud in another order |",
            "|---|---|---|---|---|---|---|---|"]
    rng = np.random.default_rng(args.seed)
    totals = np.zeros(3)
    for name, clouds in sources.items():
        truth = name.rsplit(": ", 1)[-1] if ": " in name else "chair"  # the built meshes and the real one: chairs
        refused = whole_right = right = scans = 0
        agree, noise, seen = [], [], []
        for points in clouds:
            whole = labels(points)
            if whole is None:
                continue
            whole_right += whole[0] == truth
            order = rng.permutation(len(points))
            shuffled = labels(points[order])
            if shuffled is not None:
                noise.append(float(np.mean(shuffled[1] == whole[1][order])))
            for camera in cameras(points, rng):
                index = visible_from(points, camera)
                scans += 1
                seen.append(len(index) / len(points))
                scan = labels(points[index])
                if scan is None:
                    refused += 1
                    continue
                right += scan[0] == truth
                agree.append(float(np.mean(scan[1] == whole[1][index])))
        totals += [scans, refused, right]
        rows.append(f"| {name} | {len(clouds)} | {scans} | {np.mean(seen):.2f} | {refused} | {whole_right} of "
                    f"{len(clouds)} / {right} of {scans} | {interval(agree) if agree else '-'} | "
                    f"{np.mean(noise) if noise else float('nan'):.2f} |")
        print(rows[-1], flush=True)
    rows.append(f"\nAll {int(totals[0])} scans: {int(totals[1])} refused, {int(totals[2])} taken for the right category. "
                f"{VIEWS} scans per cloud (any azimuth, elevation 5-40 degrees, 2.5-4 radii away, hidden point removal); "
                "'visible points': the share of the cloud's points a scan keeps; clouds the pipeline refuses whole are "
                "left out; the bundled models, `EditPipeline.segment` (y up). Real structures and the furniture world: "
                "4,096-point clouds at any yaw with the evaluation's noise; meshes and the real chair: 10,000 and "
                "18,000 points.")
    append_result("Single-view scans: refused, category and labels, per source", None, "\n".join(rows))


if __name__ == "__main__":
    main()
