"""The ``edit_pointcloud`` and ``pointcloud_analogy`` commands (thin: parse, check, run, write).

Inputs are read and the output folder checked before any model loads, so bad input fails fast
with one line; outputs are built in a temporary folder and renamed into place at the end.
"""
from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path
from typing import Sequence

from segmentation.cli import add_input_options
from segmentation.routing import CATEGORY_NAMES
from structedit.cli_util import add_device_option, make_parser, run_cli, seed_value, warnings_as_messages
from structedit.errors import InputError

from .edit_pipeline import CATEGORY_EDITORS, DEFAULT_EDITOR, FURNITURE_SEGMENTER
from .proposals import POOL

CATEGORIES = ("chair", *CATEGORY_EDITORS)
CATEGORY_OPTIONS = {"table": "table-editor", "storage_furniture": "storage-editor"}  # editor option per category

DEFAULT_OUT = "edits"
MAX_EDITS, MAX_POOL = 256, 64  # at most 16,384 codes decoded at once
INPUT_HELP = ("input cloud (.ply .xyz .pts .txt .npy .npz, .pcd with open3d) or mesh (.obj .off .stl .glb "
              ".gltf, .ply with faces: sampled)")


def _common_options(parser: argparse.ArgumentParser) -> None:
    add_input_options(parser)
    parser.add_argument("--seed", type=seed_value, default=0, help="seed of the edits and of sampled points")
    parser.add_argument("--out", default=DEFAULT_OUT, help="output folder")
    parser.add_argument("--overwrite", action="store_true", help="replace a non-empty output folder")
    parser.add_argument("--no-preview", action="store_true", help="do not draw the preview PNG")
    parser.add_argument("--quiet", action="store_true", help="no progress bars (warnings and the summary lines stay)")
    parser.add_argument("--no-contact", action="store_true",
                        help="skip the contact step that keeps touching parts touching after an edit")
    parser.add_argument("--segmenter", default="segmenter", help="segmentation weights: bundled name or path")
    parser.add_argument("--furniture-segmenter", default=FURNITURE_SEGMENTER,
                        help="segmentation weights that tell a chair from a table or a cabinet and segment the "
                             "latter two ('none': take every cloud for a chair)")
    parser.add_argument("--category", choices=("auto", *CATEGORIES, *CATEGORY_NAMES), default="auto",
                        help="what the cloud is: found by the furniture segmenter (auto), or named (a stool is "
                             "often taken for a table)")
    parser.add_argument("--editor", default=DEFAULT_EDITOR,
                        help=f"StructEdit weights of chairs: bundled name or path (default {DEFAULT_EDITOR}, trained "
                             "on real PartNet chairs; structedit_vae: the synthetic-world one)")
    for category, option in CATEGORY_OPTIONS.items():
        parser.add_argument(f"--{option}", default=CATEGORY_EDITORS[category],
                            help=f"StructEdit weights for the {category.replace('_', ' ')} category (PartNet's vocabulary): bundled "
                                 "name or path (e.g. one `structedit train` made on your own data)")
    parser.add_argument("--threads", type=int, default=1,
                        help="CPU threads of torch and numpy's BLAS (the models are small: one thread is fastest on most machines)")
    add_device_option(parser)


def edit_parser() -> argparse.ArgumentParser:
    parser = make_parser(
        "edit_pointcloud", "Propose structure-aware edits of a point cloud (or transfer the edit a -> b onto it).")
    parser.add_argument("cloud", help=INPUT_HELP)
    parser.add_argument("-n", type=int, default=None, help="number of edits (default: 8; one with --like)")
    parser.add_argument("--like", nargs=2, metavar=("A", "B"), default=None,
                        help="apply the edit shown by cloud A -> cloud B (default: none, propose edits)")
    parser.add_argument("--pool", type=int, default=POOL,
                        help="codes sampled per edit shown; the plausible, varied ones are shown (1: the raw samples)")
    _common_options(parser)
    return parser


def analogy_parser() -> argparse.ArgumentParser:
    parser = make_parser("pointcloud_analogy", "Apply the edit shown by image A -> image B to a point cloud.")
    parser.add_argument("image_a", help="image of the shape before the edit")
    parser.add_argument("image_b", help="image of the shape after the edit")
    parser.add_argument("cloud", help=INPUT_HELP)
    parser.add_argument("--image-encoder", default="auto",
                        help="image encoder weights: bundled name or path; auto: the bundled one of the cloud's "
                             "category (chair_image_encoder, table_image_encoder, storage_image_encoder)")
    _common_options(parser)
    return parser


def edit_main(argv: Sequence[str]) -> int:
    args = edit_parser().parse_args(argv)
    n = 8 if args.n is None else args.n
    if not 1 <= n <= MAX_EDITS:
        raise InputError(f"-n must be from 1 to {MAX_EDITS}, got {n}")
    if not 1 <= args.pool <= MAX_POOL:
        raise InputError(f"--pool must be from 1 to {MAX_POOL}, got {args.pool}")
    with warnings_as_messages("edit_pointcloud"):
        if args.like and args.n is not None:
            warnings.warn("-n is ignored with --like: a transfer gives one edit")
        inputs = [args.cloud] + list(args.like or [])
        pipe, clouds = _prepare(args, inputs)
        pipe.load(progress=not args.quiet)
        if args.like:
            result = pipe.transfer(clouds[1], clouds[2], clouds[0], seed=args.seed, progress=not args.quiet)
            info = {"mode": "transfer", "like": list(args.like)}
        else:
            pipe.pool = args.pool
            result = pipe.generate(clouds[0], n=n, seed=args.seed, progress=not args.quiet)
            info = {"mode": "generate", "n": n, "pool": args.pool}
        return _write(args, result, info)


def analogy_main(argv: Sequence[str]) -> int:
    args = analogy_parser().parse_args(argv)
    with warnings_as_messages("pointcloud_analogy"):
        from imaging.image_io import load_photo

        images = [load_photo(args.image_a), load_photo(args.image_b)]
        pipe, clouds = _prepare(args, [args.cloud], others=[args.image_a, args.image_b],
                                image_encoder=None if args.image_encoder == "auto" else args.image_encoder)
        pipe.load(progress=not args.quiet)  # the image encoder follows with the cloud's category
        result = pipe.analogy(images[0], images[1], clouds[0], seed=args.seed, progress=not args.quiet)
        return _write(args, result, {"mode": "analogy", "images": [args.image_a, args.image_b]})


def _prepare(args, inputs: list[str], image_encoder: str | None = None, others: Sequence[str] = ()):
    """Check the output folder (it may not hold any input, ``others`` included) and read the
    clouds (fast failures), then build the pipeline."""
    from .edit_pipeline import EditPipeline
    from .outputs import check_output_dir

    from structedit.cli_util import resolve_device, set_cpu_threads

    check_output_dir(args.out, args.overwrite, [*inputs, *others])
    if args.threads < 1:
        raise InputError(f"--threads must be at least 1, got {args.threads}")
    device = resolve_device(args.device)
    set_cpu_threads(args.threads)
    furniture = None if args.furniture_segmenter == "none" else args.furniture_segmenter
    pipe = EditPipeline.from_pretrained(segmenter=args.segmenter, editor=args.editor, editors=_category_editors(args),
                                        image_encoder=image_encoder,
                                        furniture_segmenter=furniture, up=args.up,
                                        category=None if args.category == "auto" else args.category,
                                        force=args.force, mesh_points=args.points, contact=not args.no_contact,
                                        keep_floor=args.keep_floor, check_up=True).to(device)
    return pipe, [pipe.read(path, seed=args.seed) for path in inputs]


def _category_editors(args) -> dict[str, str]:
    """{category: the editor weights its ``CATEGORY_OPTIONS`` option names}."""
    return {c: getattr(args, option.replace("-", "_")) for c, option in CATEGORY_OPTIONS.items()}


def _models_used(args, category: str) -> dict[str, str]:
    """{"segmenter", "editor": the weights (bundled name or path) that segmented and edited a cloud
    of ``category``, and "router": the furniture segmenter that told a chair's category}, for the
    summary JSON."""
    if category == "chair":
        routed = args.category == "auto" and args.furniture_segmenter != "none"
        return {"segmenter": args.segmenter, **({"router": args.furniture_segmenter} if routed else {}),
                "editor": args.editor}
    return {"segmenter": args.furniture_segmenter, "editor": _category_editors(args)[category]}


def _write(args, result, info: dict) -> int:
    from segmentation.point_io import output_suffix

    from structedit.atomic import staged_dir

    from .outputs import write_result

    source = Path(args.cloud)
    segmented = result.source
    info = {"input": str(source), "seed": args.seed, "category": segmented.shape.root.label, **info,
            "yaw_scores": [None if v != v else v for v in segmented.yaw_scores.tolist()],  # None: not scored
            "recognition": segmented.recognition, "up_scores": segmented.up_scores, "up_doubt": segmented.up_doubt,
            "forced": args.force, "models": _models_used(args, segmented.shape.root.label),
            "mesh_points": segmented.cloud.format.mesh_points, "device": str(args.device)}
    with staged_dir(args.out) as folder:  # checked by _prepare
        names = write_result(result, folder, source.stem, output_suffix(source), preview=not args.no_preview,
                             info=info)
    reasons = result.set_aside or [None] * len(names)
    for name, s, contact, reason in zip(names, result.summaries, result.contacts or [None] * len(names), reasons):
        dropped = f"; dropped as touching nothing: {', '.join(contact.dropped)}" if contact and contact.dropped else ""
        doubtful = f"; shown though the rules set it aside ({reason}): too few edits passed" if reason else ""
        print(f"{Path(args.out) / name.name}: {s.points_in} -> {s.points_out} points; parts kept {s.parts_kept} "
              f"(moved {s.parts_moved}, scaled {s.parts_scaled}), deleted {s.parts_deleted}, added {s.parts_added}"
              + dropped + doubtful)
    return 0


def edit_pointcloud_main() -> int:
    return run_cli("edit_pointcloud", edit_main, sys.argv[1:])


def pointcloud_analogy_main() -> int:
    return run_cli("pointcloud_analogy", analogy_main, sys.argv[1:])
