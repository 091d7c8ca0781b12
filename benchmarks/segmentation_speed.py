"""Time to segment a 10,000-point cloud into a Shape (median of several runs, one CPU thread).

python benchmarks/segmentation_speed.py [--runs 7] [--threads 1] [--model PATH]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from results import append_result  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=7)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--points", type=int, default=10000)
    p.add_argument("--model", default=None)
    args = p.parse_args()
    import torch

    from segmentation.clouds import CloudConfig, make_cloud, normalize_points
    from segmentation.segmenter import PartSegmenter
    from structedit.synthetic import build_shape, source_params

    torch.set_num_threads(args.threads)
    segmenter = PartSegmenter.from_pretrained(args.model)
    shape = build_shape("chair", source_params(0, "chair", 190), 1 * 24 + 1 * 3 + 1)
    cloud = make_cloud(shape, np.random.default_rng(0), CloudConfig(n_points=args.points))
    segmenter.segment(cloud.points)  # warm-up
    one_pass = np.arange(min(segmenter.config.n_points, args.points))[None]  # (1, n) subsample indices
    total, network = [], []
    for run in range(args.runs):
        t0 = time.perf_counter()
        segmenter.predict(normalize_points(cloud.points)[0], one_pass)  # queried at all points
        network.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        result = segmenter.segment(cloud.points, seed=run)
        total.append(time.perf_counter() - t0)
    rows = ["| step | median s | min s | max s |", "|---|---|---|---|",
            f"| segment {args.points} points -> Shape | {np.median(total):.3f} | {min(total):.3f} | {max(total):.3f} |",
            f"| one network pass ({segmenter.config.n_points} points, queried at all {args.points}; "
            f"segment makes {segmenter.passes}) | {np.median(network):.3f} | "
            f"{min(network):.3f} | {max(network):.3f} |"]
    note = (f"\n{args.runs} runs, {args.threads} torch thread(s), target < 1 s; the machine is shared, so "
            f"the minimum is the best estimate of the unloaded time. Result: {result.shape.num_nodes()} nodes.")
    append_result("Segmentation: speed", None, "\n".join(rows) + "\n" + note)


if __name__ == "__main__":
    main()
