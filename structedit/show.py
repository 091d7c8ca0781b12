"""``structedit show``: draw a shape's boxes to a PNG, coloured by semantic label.

Matplotlib (Agg backend, no display) draws the six faces of each box as a ``Poly3DCollection``.
By default only the leaf boxes are drawn (internal boxes enclose them); ``--all`` draws every node
translucently. The colour of a label path is fixed: a deterministic hash of the path picks a hue,
so the same part type has the same colour in every picture and every run. y is up.
"""
from __future__ import annotations

import colorsys
import hashlib
from pathlib import Path
from typing import Sequence

import numpy as np

from .atomic import atomic_path
from .cli_util import finite_float, make_parser
from .errors import InputError
from .shape import Shape
from .synthetic.bounds import box_corners

# the 6 faces of the unit cube [-0.5, 0.5]^3 as quads of indices into box_corners' 8 corners (CORNER_SIGNS)
_FACES = np.array([[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]])


def label_color(path: str) -> tuple[float, float, float]:
    """A fixed RGB colour in [0, 1] for a label path (hash -> hue; saturated, mid-light)."""
    h = int.from_bytes(hashlib.sha1(path.encode()).digest()[:4], "big")
    hue = (h % 3600) / 3600.0
    lightness = 0.45 + 0.15 * ((h >> 12) % 3) / 2
    return colorsys.hls_to_rgb(hue, lightness, 0.75)


def draw_shape(shape: Shape, path: str | Path, size: int = 512, azimuth: float = 60.0,
               elevation: float = 20.0, all_nodes: bool = False) -> None:
    """Write a ``size`` x ``size`` PNG of the shape's boxes coloured by label (atomically)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    if size < 32 or size > 8192:
        raise InputError(f"--size must be in 32..8192, got {size}")
    nodes = [(p, part) for p, part in shape.walk() if all_nodes or part.is_leaf]
    corners = box_corners(np.stack([part.box for _, part in nodes]))  # (B, 8, 3)
    fig = plt.figure(figsize=(size / 100, size / 100), dpi=100)
    try:
        ax = fig.add_subplot(projection="3d")
        for (label_path, part), c in zip(nodes, corners):
            # matplotlib's 3d axes have z up: draw (x, z, y) so that the shape's y is up
            quads = c[:, [0, 2, 1]][_FACES]  # (6, 4, 3)
            alpha = 0.25 if (all_nodes and not part.is_leaf) else 0.9
            ax.add_collection3d(Poly3DCollection(quads, facecolors=label_color(label_path), alpha=alpha,
                                                 edgecolors=(0.1, 0.1, 0.1, 0.6), linewidths=0.5))
        pts = corners.reshape(-1, 3)[:, [0, 2, 1]]
        center, half = (pts.max(0) + pts.min(0)) / 2, max((pts.max(0) - pts.min(0)).max() / 2, 1e-6)
        ax.set_xlim(center[0] - half, center[0] + half)
        ax.set_ylim(center[1] - half, center[1] + half)
        ax.set_zlim(center[2] - half, center[2] + half)
        ax.set_box_aspect((1, 1, 1), zoom=1.1)
        ax.view_init(elev=elevation, azim=azimuth)
        ax.set_axis_off()
        fig.subplots_adjust(0, 0, 1, 1)
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=100)
    finally:
        plt.close(fig)


def build_parser():
    parser = make_parser("structedit show", __doc__.splitlines()[0])
    parser.add_argument("shape", help="hierarchy JSON file (StructureNet / PartNet format)")
    parser.add_argument("--out", required=True, help="PNG file to write")
    parser.add_argument("--size", type=int, default=512, help="image width and height in pixels")
    parser.add_argument("--azimuth", type=finite_float, default=60.0, help="view azimuth in degrees")
    parser.add_argument("--elevation", type=finite_float, default=20.0, help="view elevation in degrees")
    parser.add_argument("--all", action="store_true", help="also draw internal boxes (translucent)")
    parser.add_argument("--taxonomy", default=None, help="taxonomy name or file (default: guessed)")
    return parser


def main(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(argv)
    from .cli_util import check_image_output, check_spares_inputs
    from .partnet_io import load_shape

    check_spares_inputs([args.shape], out=args.out)
    check_image_output("--out", args.out, (".png",))
    shape = load_shape(args.shape, args.taxonomy)
    draw_shape(shape, args.out, args.size, args.azimuth, args.elevation, args.all)
    print(f"wrote {args.out}")
    return 0
