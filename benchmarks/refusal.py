"""Refusal of what is not furniture: false refusals of furniture, refusals of everything else.

The checks of ``EditPipeline.segment`` (``segmentation.recogniser``): ``degenerate_reason`` on the
cloud, then the recogniser's score of the segmenter's global feature of the upright unit cloud
(the yaw searched) against its threshold. Furniture (``real_inputs``): held-out synthetic test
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
    from segmentation.recogniser import FurnitureRecogniser, degenerate_reason
    from segmentation.segmenter import PartSegmenter

    torch.set_num_threads(1)
    segmenter = PartSegmenter.from_pretrained()
    recogniser = FurnitureRecogniser.from_pretrained(args.recogniser)

    def check(points: np.ndarray, seed: int) -> tuple[str, float]:
        """-> (why it is refused or "", the recogniser's score (nan for a degenerate cloud))."""
        reason = degenerate_reason(points)
        if reason:
            return "degenerate: " + reason, float("nan")
        unit = Frame.fit(points).to_unit(points).astype(np.float32)
        score = float(recogniser.score(segmenter.features(unit, seed=seed))[0])
        return ("not recognised" if score > recogniser.threshold else ""), score

    furniture = {**synthetic_test_clouds(args.data, args.per_kind, args.seed), **mesh_furniture(args.meshes, args.seed),
                 **real_chair()}
    rows = ["| furniture source | clouds | refused (goal 0) | scores: median / max |", "|---|---|---|---|"]
    false_refusals = 0
    for name, clouds in furniture.items():
        results = [check(c, i) for i, c in enumerate(clouds)]
        refused = sum(bool(r) for r, _ in results)
        false_refusals += refused
        scores = [s for _, s in results]
        rows.append(f"| {name} | {len(clouds)} | {refused} | {np.nanmedian(scores):.2f} / {np.nanmax(scores):.2f} |")
        print(rows[-1], flush=True)
    rows += ["", "| not furniture | refused (goal: yes) | why | score |", "|---|---|---|---|"]
    accepted = 0
    for name, points in non_furniture(args.seed).items():
        reason, score = check(points, 0)
        accepted += not reason
        rows.append(f"| {name} | {'yes' if reason else '**no**'} | {reason or '-'} | {score:.2f} |")
        print(rows[-1], flush=True)
    rows.append(f"\nThreshold {recogniser.threshold:.2f} (the {100 * 0.99:.0f}th percentile of the training clouds' "
                f"scores times 1.5). False refusals: {false_refusals} of {sum(map(len, furniture.values()))} "
                f"furniture clouds; non-furniture accepted: {accepted} of {len(non_furniture(args.seed))}.")
    append_result("Refusal of clouds that are not furniture", None, "\n".join(rows))


if __name__ == "__main__":
    main()
