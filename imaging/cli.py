"""``structedit image2shape photo.png --out shape.json [--preview shape.png]``: image -> part hierarchy."""
from __future__ import annotations

import argparse
from typing import Sequence


def build_parser() -> argparse.ArgumentParser:
    from structedit.cli_util import add_alias, add_device_option, int_in, make_parser

    p = make_parser("structedit image2shape", "Predict a part hierarchy (StructureNet boxes) from an image of an "
                                              "object on a plain background.")
    p.add_argument("image", help="PNG/JPG (or any OpenCV format), grey, RGB or RGBA, any size")
    p.add_argument("--out", required=True, help="shape JSON to write (StructureNet hierarchy format)")
    p.add_argument("--preview", help="also draw the predicted boxes to this PNG (default: no preview)")
    p.add_argument("--image-encoder", default="image_encoder",
                   help="image encoder weights: bundled name (image_encoder: synthetic chairs, sofas, stools; "
                        "chair_image_encoder: real chairs; table_image_encoder; storage_image_encoder: "
                        "cabinets) or path")
    add_alias(p, "--weights", "--image-encoder")
    p.add_argument("--structurenet", help="StructureNet weights (default: the one the encoder was trained for)")
    p.add_argument("--preview-size", type=int_in(32, 8192), default=256, help="preview width and height in pixels")
    add_device_option(p)
    return p


def main(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(list(argv))
    import cv2

    from structedit.atomic import atomic_paths
    from structedit.cli_util import check_distinct_outputs, check_image_output, check_spares_inputs, resolve_device
    from structedit.partnet_io import save_shape

    from .image_io import load_photo
    from .image_to_structure import ImageToStructure
    from .render import render_shape

    check_spares_inputs([args.image], out=args.out, preview=args.preview)
    check_distinct_outputs(out=args.out, preview=args.preview)
    check_image_output("--preview", args.preview)
    device = resolve_device(args.device)
    image = load_photo(args.image)  # fails before the models load for a missing, corrupt or blank file
    model = ImageToStructure.from_pretrained(args.image_encoder, args.structurenet).to(device)
    shape = model.predict(image)
    with atomic_paths(args.out, args.preview) as (out, preview_out):  # both files or neither
        save_shape(shape, out)
        if args.preview and not cv2.imwrite(str(preview_out), render_shape(shape, size=args.preview_size)[..., ::-1]):
            raise OSError(f"cannot write preview {args.preview}")
    print(f"wrote {args.out} ({shape.num_nodes()} parts, {len(shape.leaves())} leaves)"
          + (f" and {args.preview}" if args.preview else ""))
    return 0
