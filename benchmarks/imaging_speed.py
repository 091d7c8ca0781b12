"""Rendering throughput (images/s at 128x128, a typical synthetic chair) and image -> Shape latency.

python benchmarks/imaging_speed.py [--weights imaging/weights/image_encoder.pt] [--threads 1]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).parent))
from results import append_result  # noqa: E402

from imaging.augment import render_augmented  # noqa: E402
from imaging.camera import Camera  # noqa: E402
from imaging.render import render_points, render_shape  # noqa: E402
from structedit.distances import shape_points  # noqa: E402
from structedit.synthetic import build_shape, source_params  # noqa: E402


def rate(fn, n: int) -> float:
    """Calls per second of fn(i) over n calls (after one warm-up call)."""
    fn(0)
    start = time.perf_counter()
    for i in range(n):
        fn(i)
    return n / (time.perf_counter() - start)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--weights", default=None, help="image encoder (default: bundled)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--n", type=int, default=50)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    shape = build_shape("chair", source_params(0, "chair", 0), 30)  # H back, T arms, H stretchers
    cams = [Camera(azimuth=a, elevation=20) for a in np.linspace(0, 360, args.n, endpoint=False)]
    points = shape_points(shape, 2048)
    rows = [
        ("render_shape 128px, anti-aliased (supersample 2)", rate(lambda i: render_shape(shape, cams[i % len(cams)]), args.n)),
        ("render_shape 128px, supersample 1", rate(lambda i: render_shape(shape, cams[i % len(cams)], supersample=1), args.n)),
        ("render_points 2048 points 128px", rate(lambda i: render_points(points, None, cams[i % len(cams)]), args.n)),
        ("training sample (randomised render 128px -> 96px crop)",
         rate(lambda i: render_augmented(shape, np.random.default_rng(i)), args.n)),
    ]
    table = [f"Shape: synthetic chair with {len(shape.leaves())} leaf boxes; {args.threads} torch thread(s).", "",
             "| what | per second | ms each |", "|---|---|---|"]
    table += [f"| {name} | {r:.1f} | {1000 / r:.1f} |" for name, r in rows]
    try:
        from imaging.image_to_structure import ImageToStructure

        model = ImageToStructure.from_pretrained(args.weights)
        photo = render_shape(shape, Camera(azimuth=40, elevation=25), 256, colors="shaded")
        latency = 1000 / rate(lambda i: model.predict(photo), max(args.n // 2, 5))
        table.append(f"| ImageToStructure.predict (256px image: crop, encode, decode) | {1000 / latency:.1f} | {latency:.1f} |")
    except FileNotFoundError as e:
        table.append(f"| ImageToStructure.predict | n/a | ({e}) |")
    append_result("Imaging: render throughput and prediction latency", None, "\n".join(table))


if __name__ == "__main__":
    main()
