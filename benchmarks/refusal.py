"""Refusal of what is not furniture: false refusals of furniture, refusals of everything else.

The checks of ``EditPipeline.segment`` (``segmentation.recogniser``): ``degenerate_reason`` on the
cloud (one spot, few distinct points, a line, a plane, a filled volume: ``local_dimension``), then,
on its segmentation (the yaw searched), the recogniser's score of the segmenter's global feature
against its threshold and ``check_structure`` (a seat with legs or a back, the seat spanning at
most ``SEAT_SPAN`` of the height: ``seat_span``). Furniture (``real_inputs``): held-out synthetic
test shapes with scan-like noise per kind, chairs, stools and sofas built as meshes and sampled,
the real PartNet chair, and, not looked at while the checks were designed, meshes built from
another seed and ``scan_variants`` (a side cut off, heavier noise, 2,000 points) of the synthetic
test clouds and of those meshes (goal: no refusal). Not furniture: spheres, boxes, cylinders,
cones, a torus, a car, a floor lamp, a mug, the real PartNet bottle, noise, a plane, a line,
repeated points (goal: all refused). The recogniser is fitted on training clouds only
(``python -m segmentation.recogniser``); nothing here is fitted or tuned.

``python benchmarks/refusal.py [--data /work/data/synth --per-kind 20 --meshes 12 --recogniser PATH]``
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from real_inputs import (MESH_POINTS, mesh_furniture, non_furniture, real_chair, scan_variants,  # noqa: E402
                         synthetic_test_clouds)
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
    from segmentation.recogniser import (MARGIN, MAX_DIMENSION, QUANTILE, SEAT_SPAN, FurnitureRecogniser,
                                         NotFurnitureError, check_structure, degenerate_reason, distinct_points,
                                         local_dimension, seat_span)
    from segmentation.segmenter import PartSegmenter

    torch.set_num_threads(1)
    segmenter = PartSegmenter.from_pretrained()
    segmenter.passes = SEGMENT_PASSES
    recogniser = FurnitureRecogniser.from_pretrained(args.recogniser)
    nan = float("nan")
    timings: dict[str, list[float]] = {}  # seconds per check on the clouds of MESH_POINTS points
    load = os.getloadavg()[0]

    def check(points: np.ndarray, seed: int) -> tuple[str, dict]:
        """-> (why it is refused or "", {"network": score over threshold, "seat": seat span, "dimension":
        local dimension}; nan where not measured)."""
        start = time.perf_counter()
        reason = degenerate_reason(points)
        elapsed = {"degenerate_reason": time.perf_counter() - start}
        dimension = nan
        if np.ptp(points, axis=0).max() > 0:
            start = time.perf_counter()
            distinct = distinct_points(points)
            elapsed["of which distinct_points"] = time.perf_counter() - start
            dimension = local_dimension(distinct)
            elapsed["of which local_dimension"] = time.perf_counter() - start - elapsed["of which distinct_points"]
        if reason:
            return "degenerate: " + reason.split(" (")[0], {"network": nan, "seat": nan, "dimension": dimension}
        unit = Frame.fit(points).to_unit(points).astype(np.float32)
        result = segmenter.segment(unit, seed=seed)
        start = time.perf_counter()
        values = recogniser.scores(result.features)
        elapsed["network score"] = time.perf_counter() - start
        values.update(seat=seat_span(result.shape, unit, result.point_part), dimension=dimension)
        refused = ["network"] if values["network"] > 1 else []
        start = time.perf_counter()
        try:
            check_structure(result.shape, unit, result.point_part)
        except NotFurnitureError as e:
            refused.append("a seat alone" if "legs or a back;" in str(e) else "a tall seat")
        elapsed["check_structure"] = time.perf_counter() - start
        if len(points) == MESH_POINTS:
            for k, v in elapsed.items():
                timings.setdefault(k, []).append(v)
        return (f"not recognised ({', '.join(refused)})" if refused else ""), values

    synthetic = synthetic_test_clouds(args.data, args.per_kind, args.seed)
    held_out = mesh_furniture(args.meshes, args.seed + 1)
    furniture = {**synthetic, **mesh_furniture(args.meshes, args.seed), **real_chair(),
                 **{f"{k}, seed {args.seed + 1}": v for k, v in held_out.items()}}
    for source, clouds in (("synthetic test", [c for v in synthetic.values() for c in v]),
                           (f"mesh, seed {args.seed + 1}", [c for v in held_out.values() for c in v])):
        furniture.update({f"{source}, {k}": v for k, v in scan_variants(clouds, args.seed).items()})
    rows = ["| furniture source | clouds | refused (goal 0) | why | network score: median / max | seat span: "
            "median / max | local dimension: median / max |", "|---|---|---|---|---|---|---|"]
    false_refusals = 0
    for name, clouds in furniture.items():
        results = [check(c, i) for i, c in enumerate(clouds)]
        refused = [r for r, _ in results if r]
        false_refusals += len(refused)
        why = "; ".join(f"{refused.count(r)} {r}" for r in sorted(set(refused))) or "-"
        cells = [f"{np.nanmedian(v):.2f} / {np.nanmax(v):.2f}" for v in
                 ([s[k] for _, s in results] for k in ("network", "seat", "dimension"))]
        rows.append(f"| {name} | {len(clouds)} | {len(refused)} | {why} | " + " | ".join(cells) + " |")
        print(rows[-1], flush=True)
    rows += ["", "| not furniture | refused (goal: yes) | why | network score | seat span | local dimension |",
             "|---|---|---|---|---|---|"]
    accepted = 0
    others = non_furniture(args.seed)
    for name, points in others.items():
        reason, values = check(points, 0)
        accepted += not reason
        rows.append(f"| {name} | {'yes' if reason else '**no**'} | {reason or '-'} | {values['network']:.2f} | "
                    f"{values['seat']:.2f} | {values['dimension']:.2f} |")
        print(rows[-1], flush=True)
    rows.append(f"\nNetwork scores are over the model's threshold (above 1: refused; the threshold is the "
                f"{100 * QUANTILE:.0f}th percentile of the training clouds' scores times {MARGIN}); the seat span is "
                f"the height the seat's points span over the shape's (above {SEAT_SPAN:.2f}: refused); the local "
                f"dimension is 2 on surfaces, 3 in a volume (above {MAX_DIMENSION}: refused). False refusals: "
                f"{false_refusals} of {sum(map(len, furniture.values()))} furniture clouds; non-furniture accepted: "
                f"{accepted} of {len(others)}.")
    rows.append(f"\nTime of the checks on the {sum(len(v) for v in timings.values()) // len(timings)} clouds of "
                f"{MESH_POINTS:,} points that were segmented (median, 1 thread, load average {load:.1f} at the start): "
                + ", ".join(f"{k} {1e3 * np.median(v):.1f} ms" for k, v in timings.items())
                + " (the segmentation itself, which computes the network's feature, not counted).")
    append_result("Refusal of clouds that are not furniture", None, "\n".join(rows))


if __name__ == "__main__":
    main()
