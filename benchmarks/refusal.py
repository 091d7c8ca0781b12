"""Refusal of what is not furniture: false refusals of furniture, refusals of everything else.

The checks of ``EditPipeline.segment`` (``segmentation.recogniser``): ``degenerate_reason`` on the
cloud, then, on its segmentation (the yaw searched), the recogniser's two scores (the segmenter's
global feature, the shape descriptor) against their thresholds and ``check_structure`` (a seat
with legs or a back). Furniture (``real_inputs``): held-out synthetic test
shapes with scan-like noise per kind, chairs, stools and sofas built as meshes and sampled, the
real PartNet chair (goal: no refusal). Not furniture: spheres, boxes, cylinders, cones, a torus,
a car, a floor lamp, a mug, the real PartNet bottle, noise, a plane, a line, repeated points (goal:
all refused). The recogniser is fitted on training clouds only (``python -m segmentation.recogniser``);
nothing here is fitted or tuned.

``python benchmarks/refusal.py [--data /work/data/synth --per-kind 20 --meshes 12 --recogniser PATH]``
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from real_inputs import mesh_furniture, non_furniture, real_chair, synthetic_test_clouds  # noqa: E402
from results import append_result  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", default="/work/data/synth")
    p.add_argument("--per-kind", type=int, default=20, help="synthetic test clouds per kind")
    p.add_argument("--meshes", type=int, default=12, help="mesh chairs (a third as many stools and sofas)")
    p.add_argument("--recogniser", default=None, help="recogniser file (default: the bundled one)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    import torch

    from pipeline.frame import Frame
    from pipeline.edit_pipeline import SEGMENT_PASSES
    from segmentation.recogniser import FurnitureRecogniser, NotFurnitureError, check_structure, degenerate_reason
    from segmentation.segmenter import PartSegmenter

    torch.set_num_threads(1)
    segmenter = PartSegmenter.from_pretrained()
    segmenter.passes = SEGMENT_PASSES
    recogniser = FurnitureRecogniser.from_pretrained(args.recogniser)

    def check(points: np.ndarray, seed: int) -> tuple[str, dict]:
        """-> (why it is refused or "", the recogniser's scores over their thresholds (nan if degenerate))."""
        reason = degenerate_reason(points)
        if reason:
            return "degenerate: " + reason, {"network": float("nan"), "geometry": float("nan")}
        unit = Frame.fit(points).to_unit(points).astype(np.float32)
        result = segmenter.segment(unit, seed=seed)
        scores = recogniser.scores(result.features, unit)
        refused = [k for k, v in scores.items() if v > 1]
        try:
            check_structure(result.shape)
        except NotFurnitureError:
            refused.append("a seat alone")
        return (f"not recognised ({', '.join(refused)})" if refused else ""), scores

    furniture = {**synthetic_test_clouds(args.data, args.per_kind, args.seed), **mesh_furniture(args.meshes, args.seed),
                 **real_chair()}
    rows = ["| furniture source | clouds | refused (goal 0) | network score: median / max | geometry score: "
            "median / max |", "|---|---|---|---|---|"]
    false_refusals = 0
    for name, clouds in furniture.items():
        results = [check(c, i) for i, c in enumerate(clouds)]
        refused = sum(bool(r) for r, _ in results)
        false_refusals += refused
        net, geo = ([s[k] for _, s in results] for k in ("network", "geometry"))
        rows.append(f"| {name} | {len(clouds)} | {refused} | {np.nanmedian(net):.2f} / {np.nanmax(net):.2f} | "
                    f"{np.nanmedian(geo):.2f} / {np.nanmax(geo):.2f} |")
        print(rows[-1], flush=True)
    rows += ["", "| not furniture | refused (goal: yes) | why | network score | geometry score |", "|---|---|---|---|---|"]
    accepted = 0
    for name, points in non_furniture(args.seed).items():
        reason, scores = check(points, 0)
        accepted += not reason
        rows.append(f"| {name} | {'yes' if reason else '**no**'} | {reason or '-'} | {scores['network']:.2f} | "
                    f"{scores['geometry']:.2f} |")
        print(rows[-1], flush=True)
    rows.append(f"\nScores are over each model's threshold (above 1: refused; a threshold is the {100 * 0.99:.0f}th "
                f"percentile of the training clouds' scores times 1.5). False refusals: {false_refusals} of "
                f"{sum(map(len, furniture.values()))} furniture clouds; non-furniture accepted: {accepted} of "
                f"{len(non_furniture(args.seed))}.")
    append_result("Refusal of clouds that are not furniture", None, "\n".join(rows))


if __name__ == "__main__":
    main()
