"""``structedit segment cloud.ply --out parts.json [--labels labelled.ply]``: cloud -> part hierarchy.

Reads any cloud or mesh ``segmentation.point_io`` reads (meshes sampled to ``--points``), turns it
upright (``--up``), refuses degenerate clouds and clouds the recogniser does not take for
furniture (``segmentation.recogniser``; ``--force`` segments them anyway), segments it with
``PartSegmenter`` (the yaw is searched; ``--segmenter auto``, the default, routes it as
``edit_pointcloud`` does, ``segmentation.routing``: the furniture segmenter tells the category and
segments a table or a cabinet in PartNet's vocabulary, the chair segmenter segments a chair; a
named segmenter segments every cloud), writes the
hierarchy as StructureNet/PartNet JSON in the input's frame and, with ``--labels``, the cloud
(its points in the input's order, with its own colours, normals and properties) plus per-point
``semantic`` (taxonomy id of the point's leaf label), ``instance`` (leaf index, -1 for outliers)
and ``part`` (index into the hierarchy's pre-order nodes); a floor found under the shape
(``segmentation.floor``; ``--keep-floor`` keeps it) is not segmented and its points get -1.
"""
from __future__ import annotations

import argparse
from typing import Sequence


MAX_MESH_POINTS = 10_000_000  # points sampled on a mesh: 240 MB of float64, ten times the largest scan timed


def add_input_options(parser: argparse.ArgumentParser) -> None:
    """--up, --points, --force and --keep-floor: how an input file is read and checked (every cloud command)."""
    from structedit.cli_util import int_in

    from .orientation import UP_AXES
    from .upright import AUTO_UP

    parser.add_argument("--up", choices=(*UP_AXES, AUTO_UP), default="y",
                        help="the input's up axis (ModelNet files: z); auto: found by the furniture segmenter's "
                             "upright model (segmentation.upright), which expects y or z more often than the others")
    parser.add_argument("--points", type=int_in(1, MAX_MESH_POINTS), default=10_000,
                        help="points sampled on a mesh input (seeded by --seed)")
    parser.add_argument("--force", action="store_true",
                        help="go on with a cloud refused as degenerate or not furniture")
    parser.add_argument("--keep-floor", action="store_true",
                        help="keep a floor found under the shape as part of it (by default it is left out: "
                             "segmentation.floor)")


def build_parser() -> argparse.ArgumentParser:
    from structedit.cli_util import add_alias, add_device_option, make_parser, seed_value

    from .routing import CATEGORIES, CATEGORY_NAMES

    p = make_parser("structedit segment", __doc__.splitlines()[0])
    p.add_argument("cloud", help="input point cloud or mesh (any format edit_pointcloud reads)")
    p.add_argument("--out", required=True, help="output hierarchy JSON")
    p.add_argument("--labels", default=None,
                   help="also write the cloud with its labels to this file: .ply or .npz (named properties), "
                        ".xyz/.txt/.pts or .npy (semantic, instance and part as the last three columns)")
    p.add_argument("--segmenter", default="auto",
                   help="segmenter weights: bundled name or path; auto: the furniture segmenter tells the category, "
                        "a chair goes on to the chair segmenter")
    add_alias(p, "--model", "--segmenter")
    p.add_argument("--category", choices=("auto", *CATEGORIES, *CATEGORY_NAMES), default="auto",
                   help="what the cloud is: found by the segmenter (auto), or named (a stool is often taken for "
                        "a table)")
    p.add_argument("--seed", type=seed_value, default=0, help="seed of the network's point subsample and of mesh sampling")
    add_input_options(p)
    p.add_argument("--threads", type=int, default=1, help="CPU threads of torch and numpy's BLAS")
    add_device_option(p)
    return p


def main(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(list(argv))
    import sys

    import numpy as np

    from structedit.atomic import atomic_paths
    from structedit.cli_util import (check_distinct_outputs, check_spares_inputs, make_output_folders, resolve_device,
                                     set_cpu_threads)
    from structedit.errors import InputError
    from structedit.partnet_io import save_shape

    from .floor import floor_mask
    from .strays import stray_mask
    from .orientation import rotate_shape, up_matrix
    from .point_io import check_points, format_with_properties, read_cloud, write_cloud
    from .recogniser import NotFurnitureError, check_furniture, check_structure, recogniser_for
    from .routing import AUTO, CATEGORY_NAMES, WEIGHTS, segment_routed
    from .segmenter import PartSegmenter
    from .subset import MAX_SEGMENT_POINTS, distinct_subset, spread_labels
    from .upright import AUTO_UP, find_up, up_doubt, upright_model_for

    if args.threads < 1:
        raise InputError(f"--threads must be at least 1, got {args.threads}")
    device = resolve_device(args.device)
    set_cpu_threads(args.threads)
    check_spares_inputs([args.cloud], out=args.out, labels=args.labels)
    check_distinct_outputs(out=args.out, labels=args.labels)
    cloud = read_cloud(args.cloud, points=args.points, seed=args.seed)
    make_output_folders(out=args.out, labels=args.labels)  # before the work, not after it
    located = np.flatnonzero(np.isfinite(cloud.points).all(axis=1))  # as edit_pointcloud, NaN points left out
    if len(located) < len(cloud):
        print(f"structedit segment: warning: left out {len(cloud) - len(located)} points with NaN or infinite "
              "coordinates (labels -1)", file=sys.stderr)
    stray = stray_mask(cloud.points[located])
    if stray.any():  # outliers: as edit_pointcloud, left out
        print(f"structedit segment: warning: {args.cloud}: left out {stray.sum()} stray points (outliers: no near "
              "neighbours; labels -1)", file=sys.stderr)
        located = located[~stray]
    points = check_points(cloud.points[located], where=args.cloud)  # at least 256, as edit_pointcloud
    label_names = ("semantic", "instance", "part")
    labels_format = format_with_properties(cloud, args.labels, label_names) if args.labels else None
    if not args.force:
        check_furniture(points, args.cloud)
    category = None if args.category == AUTO else CATEGORY_NAMES.get(args.category, args.category)
    load = lambda path: PartSegmenter.from_pretrained(WEIGHTS[path]).to(device)
    furniture = load("furniture") if args.up == AUTO_UP or (args.segmenter == AUTO and category != "chair") else None
    found_up, upright_model = args.up == AUTO_UP, upright_model_for(WEIGHTS["furniture"]) if furniture else None
    up = find_up(points, furniture, upright_model, args.seed)[0] if found_up else args.up
    doubt = up_doubt(up, *find_up(points, furniture, upright_model, args.seed)) if upright_model and not found_up else None
    if doubt:
        print(f"structedit segment: warning: {args.cloud}: {doubt}", file=sys.stderr)
    turn = up_matrix(up)
    upright = points @ turn.T
    floor = np.zeros(len(upright), dtype=bool) if args.keep_floor else floor_mask(upright)
    if floor.any():
        print(f"structedit segment: warning: left out {floor.sum()} points of a floor under the shape (labels -1; "
              "--keep-floor segments them with it)", file=sys.stderr)
    body = np.flatnonzero(~floor)  # the shape's points
    if floor.any():  # the floor's ragged edge, alone now, is stray too
        stray = stray_mask(upright[body])
        if stray.any():
            print(f"structedit segment: warning: {args.cloud}: left out {stray.sum()} stray points next to the floor "
                  "(labels -1)", file=sys.stderr)
            body = body[~stray]
    check_points(upright[body], 1, args.cloud)
    index = body[distinct_subset(upright[body], MAX_SEGMENT_POINTS, args.seed)]  # the file's point order changes nothing
    if len(index) < len(body):
        print(f"structedit segment: warning: {len(body)} points: segmenting a random subset of {MAX_SEGMENT_POINTS}; "
              "the other points take the labels of the nearest one", file=sys.stderr)
    seen = upright[index]
    if args.segmenter == AUTO:
        furniture = furniture if category != "chair" else None  # a named chair needs no classification
        result, path = segment_routed(seen, load("chair"), furniture, category, seed=args.seed)
        weights = WEIGHTS[path]
    else:
        weights = args.segmenter
        result = PartSegmenter.from_pretrained(weights).to(device).segment(seen, seed=args.seed, category=category)
    if not args.force:
        recogniser = recogniser_for(weights)
        try:
            if recogniser is not None:
                recogniser.check(result.features, args.cloud)
            check_structure(result.shape, seen, result.point_part, args.cloud)
        except NotFurnitureError as error:  # as edit_pointcloud: the axis may be the cause
            if found_up:
                raise
            raise NotFurnitureError(f"{error} (read with {up} up: if the file's up axis is another, --up names it "
                                    "and --up auto finds it)") from None
    shape = rotate_shape(result.shape, turn.T)
    with atomic_paths(args.out, args.labels) as (out, labels_out):  # both files or neither
        save_shape(shape, out)
        if args.labels:
            seen_labels = np.stack([result.semantic, result.instance, result.point_part], axis=1).astype(np.int32)
            labels = np.full((len(cloud), 3), -1, dtype=np.int32)  # the floor's, stray and NaN points' stay -1
            labels[located[body]] = spread_labels(upright[body], np.searchsorted(body, index), seen_labels)
            labelled = cloud.subset(np.arange(len(cloud)))
            labelled.properties.update({k: labels[:, i] for i, k in enumerate(label_names)})
            write_cloud(labelled, labels_out, labels_format)
    leaves, found = shape.leaves(), " (found)" if found_up else ""
    print(f"{len(points)} points -> a {shape.root.label.replace('_', ' ')} of {shape.num_nodes()} parts "
          f"({len(leaves)} leaves, by {weights}; up {up}{found}, yaw {int(round(np.degrees(result.yaw)))} degrees); "
          f"wrote {args.out}" + (f" and {args.labels}" if args.labels else ""))
    return 0
