"""``structedit segment cloud.ply --out parts.json [--labels labelled.ply]``: cloud -> part hierarchy.

Reads PLY (ascii / binary), XYZ/PTS/TXT, NPY or NPZ (``point_io.read_points``), segments it with
``PartSegmenter`` (bundled weights unless ``--model``), writes the hierarchy as StructureNet/PartNet
JSON in the input's frame and, with ``--labels``, the cloud as a PLY with per-point ``semantic``
(taxonomy id of the point's leaf label), ``instance`` (leaf index, -1 for outliers) and ``part``
(index into the hierarchy's pre-order nodes).
"""
from __future__ import annotations

import argparse
from typing import Sequence


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="structedit segment", description=__doc__.splitlines()[0])
    p.add_argument("cloud", help="input point cloud (.ply, .xyz, .pts, .txt, .npy, .npz), y up")
    p.add_argument("--out", required=True, help="output hierarchy JSON")
    p.add_argument("--labels", default=None, help="also write the labelled cloud to this PLY file")
    p.add_argument("--model", default=None, help="segmenter weights (default: the bundled ones)")
    p.add_argument("--seed", type=int, default=0, help="seed of the network's point subsample")
    return p


def main(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(list(argv))
    from structedit.partnet_io import save_shape

    from .point_io import read_points, write_labelled_ply
    from .segmenter import PartSegmenter

    points = read_points(args.cloud)
    result = PartSegmenter.from_pretrained(args.model).segment(points, seed=args.seed)
    save_shape(result.shape, args.out)
    if args.labels:
        write_labelled_ply(args.labels, points, result.semantic, result.instance, result.point_part)
    leaves = result.shape.leaves()
    print(f"{len(points)} points -> {result.shape.num_nodes()} parts ({len(leaves)} leaves); wrote {args.out}"
          + (f" and {args.labels}" if args.labels else ""))
    return 0
