"""Stray points around furniture (a scan's outliers): the category the pipeline takes the cloud
for and how its points are labelled, with the strays left out (``segmentation.strays``, the
default) and kept (that step turned off here), per data source.

Each held-out cloud (y up) as it is, with 0.25% and 1% of its point count added as strays
(uniform in a box three times its extent, seeded), and on a floor disc (``floor.with_floor``) with
1% strays over the floor out to the cloud's height. Reported: clouds taken for their true category,
clouds refused, and the share of the furniture's points whose part has the label it has in the
segmentation of the clean cloud (bootstrap interval over the clouds). Sources as ``floor.py``:
real PartNet structures (box-part clouds) and furniture-world point sets of the test splits, the
furniture world's test shapes rebuilt as meshes, chair, stool and sofa meshes built here, the
real PartNet chair.

``python benchmarks/strays.py [--per-category 10]``
"""
from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from floor import point_labels, with_floor  # noqa: E402
from furniture_routing import CATEGORY, held_out_structures  # noqa: E402
from real_inputs import furniture_world_meshes, mesh_furniture, real_chair, source_options  # noqa: E402
from results import append_result, interval  # noqa: E402

SHARES = (0.0025, 0.01)


def with_strays(points: np.ndarray, share: float, rng: np.random.Generator, floor: np.ndarray | None = None) -> np.ndarray:
    """``points`` (N, 3) and ``share`` x N strays: uniform in a box three times their extent, or,
    with a ``floor`` (M, 3), over the floor's extent from its level to the points' top."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    count = max(1, int(round(share * len(points))))
    if floor is None:
        low, high = (lo + hi) / 2 - 1.5 * (hi - lo), (lo + hi) / 2 + 1.5 * (hi - lo)
    else:
        low, high = floor.min(axis=0), np.maximum(floor.max(axis=0), hi)
    return np.concatenate([points, rng.uniform(low, high, size=(count, 3))])


def true_category(source: str) -> str:
    """The category a source's clouds are: the part after the colon (a root label), else a chair
    (built meshes, the real chair)."""
    return CATEGORY.get(source.split(": ")[-1], source.split(": ")[-1]) if ": " in source else "chair"


def main() -> None:
    args = source_options(__doc__.splitlines()[0], per_category=10).parse_args()
    import torch

    import pipeline.edit_pipeline as edit_pipeline
    from pipeline import EditPipeline
    from structedit.errors import InputError

    torch.set_num_threads(1)
    warnings.simplefilter("ignore")
    sources: dict[str, list[np.ndarray]] = dict(held_out_structures(args.sa, args.furniture, args.per_category, args.seed))
    for category, clouds in furniture_world_meshes(args.per_category // 2, sources=300).items():
        sources[f"furniture world, rebuilt meshes: {CATEGORY.get(category, category)}"] = clouds
    sources.update(mesh_furniture(args.meshes, args.seed))
    sources.update(real_chair())
    pipe = EditPipeline.from_pretrained()
    forced = EditPipeline.from_pretrained(force=True)
    strays_found = edit_pipeline.stray_mask
    conditions = [f"{100 * s:g}% strays" for s in SHARES] + [f"a floor and {100 * SHARES[-1]:g}% strays"]
    rows = ["| source | clouds | condition | strays | right category | refused | points labelled as in the clean cloud |",
            "|---|---|---|---|---|---|---|"]
    rng = np.random.default_rng(args.seed)
    for name, clouds in sources.items():
        truth = true_category(name)
        stats = {(c, m): {"right": 0, "refused": 0, "same": []} for c in conditions for m in ("left out", "kept")}
        for points in clouds:
            clean = point_labels(forced, points, 0)
            made = [with_strays(points, s, rng) for s in SHARES]
            floor = with_floor(points, rng)
            made.append(with_strays(np.concatenate([points, floor]), SHARES[-1], rng, floor))
            for condition, cloud in zip(conditions, made):
                for mode in ("left out", "kept"):
                    edit_pipeline.stray_mask = strays_found if mode == "left out" else (
                        lambda p: np.zeros(len(p), dtype=bool))
                    s = stats[condition, mode]
                    try:
                        s["right"] += pipe.segment(cloud, 0).shape.root.label == truth
                    except InputError:
                        s["refused"] += 1
                    s["same"].append(np.mean(point_labels(forced, cloud, 0)[:len(points)] == clean))
            edit_pipeline.stray_mask = strays_found
        for (condition, mode), s in stats.items():
            rows.append(f"| {name} | {len(clouds)} | {condition} | {mode} | {s['right']} | {s['refused']} | "
                        f"{interval(s['same'])} |")
            print(rows[-1], flush=True)
    append_result("Stray points around the furniture: category, refusals and labels, strays left out or kept", None,
                  "\n".join(rows) + "\n\nEach cloud y up with strays added (module docstring of "
                  "`benchmarks/strays.py`); `EditPipeline.segment` with the bundled models (labels: `force`); "
                  "'kept': the stray step turned off in the same run; intervals: bootstrap over the clouds.")


if __name__ == "__main__":
    main()
