"""Edited clouds against the clouds of the target shapes, on synthetic test tuples (A, B, C, D).

For each tuple (dataset seed 0, test sources 150-199: unseen by models trained on up to 200
sources) every shape's cloud is sampled on its leaf-box surfaces (``sample_box_surfaces``, with the
ground-truth part of every point), and each edited cloud of C is compared with D's cloud by the
symmetric Chamfer distance (mean of the two directed mean nearest-neighbour distances, not squared:
``geo_distance`` on point sets). Means are divided by r_N = the mean distance C -> D over the same
tuples, i.e. the Identity edit (C's cloud unchanged) scores 1.

- floor: a second sample of D's surfaces (the best any cloud can do);
- GT delta: ``compute_delta(C, D)`` back-projected onto C's cloud with the GT segmentation;
- transfer, GT segmentation: StructEdit's transfer of A -> B onto C (shapes from the GT labels);
- transfer, full pipeline: ``EditPipeline.transfer(cloud A, cloud B, cloud C)`` (segmenter included).

``--frames input`` (default) compares the edited clouds in C's frame with D's cloud as it is;
``--frames own`` first puts every cloud in its own unit frame (the middle of its bounding box at the
origin, its farthest point at 1), as the set normalises each shape: D is not where an edit of C
standing on C's floor is (``structedit.contact.on_the_floor`` puts the pipeline's edits there).

``python benchmarks/pipeline_accuracy.py [--tuples 30] [--points 2048] [--no-segmenter] [--frames input|own]``
"""
from __future__ import annotations

import argparse
from functools import partial
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import append_result  # noqa: E402

COLUMNS = ("chair", "sofa", "stool", "chair->sofa", "chair->stool")
TEST_SOURCES = range(150, 200)


def own_frame(points: np.ndarray) -> np.ndarray:
    """points (N, 3) in their own unit frame: the middle of their bounding box at the origin, the
    farthest of them at distance 1."""
    centred = points - (points.min(axis=0) + points.max(axis=0)) / 2
    return centred / max(float(np.linalg.norm(centred, axis=1).max()), 1e-12)


def chamfer_np(a: np.ndarray, b: np.ndarray, own: bool = False) -> float:
    """Chamfer of two clouds (N, 3), (M, 3); ``own``: each in its own unit frame (``own_frame``)."""
    from structedit.chamfer import chamfer

    if own:
        a, b = own_frame(a), own_frame(b)

    with torch.no_grad():
        return float(chamfer(torch.as_tensor(a, dtype=torch.float32)[None], torch.as_tensor(b, dtype=torch.float32)[None])[0])


def load(kind: str, shape_id: int):
    from structedit.synthetic import build_shape, source_params

    return build_shape(kind, source_params(0, kind, shape_id // 96), shape_id % 96)


def labelled_points(shape, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) points on the leaf boxes and the pre-order part of each."""
    from structedit.box import sample_box_surfaces

    leaves = np.array([i for i, p in enumerate(shape.parts()) if p.is_leaf])
    points, which = sample_box_surfaces(shape.leaf_boxes(), n, seed)
    return points, leaves[which]


def gt_segmented(shape, points, part):
    from pipeline.edit_pipeline import SegmentedCloud
    from pipeline.frame import Frame
    from segmentation.point_io import PointCloud

    frame = Frame.fit(points)
    return SegmentedCloud(PointCloud(points), frame, frame.shape_to_unit(shape), part)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tuples", type=int, default=30, help="tuples per column")
    parser.add_argument("--points", type=int, default=2048, help="points per cloud")
    parser.add_argument("--no-segmenter", action="store_true", help="skip the full-pipeline rows")
    parser.add_argument("--editor", default="structedit_vae", help="StructEdit weights (default: bundled)")
    parser.add_argument("--segmenter", default=None, help="segmenter weights (default: bundled)")
    parser.add_argument("--print-only", action="store_true", help="print the table, do not append it to RESULTS.md")
    parser.add_argument("--label", default="", help="words added to the section's heading")
    parser.add_argument("--frames", choices=("input", "own"), default="input",
                        help="compare in C's frame (input) or each cloud in its own unit frame (own)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)

    from pipeline import EditPipeline
    from structedit.synthetic.transfer import column_kinds, sample_tuples
    from structedit.delta import compute_delta

    # the synthetic world is chairs, sofas and stools, all chairs: not routed (a stool read as a table is refused),
    # and every tuple is measured (force: a cloud the recogniser doubts is edited all the same)
    distance = partial(chamfer_np, own=args.frames == "own")
    pipe = EditPipeline.from_pretrained(segmenter=args.segmenter, editor=args.editor, furniture_segmenter=None,
                                        force=True)
    rows = []
    start = time.time()
    for column in COLUMNS:
        src_kind, dst_kind = column_kinds(column)
        scores = {k: [] for k in ("identity", "floor", "gt_delta", "transfer_gt_seg", "transfer_pipeline")}
        for t, (a, b, c, d) in enumerate(sample_tuples(column, TEST_SOURCES, seed=0, n=args.tuples)):
            shapes = [load(src_kind, a), load(src_kind, b), load(dst_kind, c), load(dst_kind, d)]
            (pa, _), (pb, _), (pc, part_c), (pd, _) = [labelled_points(s, args.points, 4 * t + k) for k, s in enumerate(shapes)]
            target = pd
            scores["identity"].append(distance(pc, target))
            scores["floor"].append(distance(labelled_points(shapes[3], args.points, 10_000 + t)[0], target))
            seg_c = gt_segmented(shapes[2], pc, part_c)
            unit_d = seg_c.frame.shape_to_unit(shapes[3])
            gt = pipe.apply(seg_c, [compute_delta(seg_c.shape, unit_d)], seed=t)
            scores["gt_delta"].append(distance(gt.clouds[0].points, target))
            delta = pipe.transfer_delta(shapes[0], shapes[1], seg_c.shape)
            scores["transfer_gt_seg"].append(distance(pipe.apply(seg_c, [delta], seed=t).clouds[0].points, target))
            if not args.no_segmenter:
                full = pipe.transfer(pa, pb, pc, seed=t)
                scores["transfer_pipeline"].append(distance(full.clouds[0].points, target))
        r_n = float(np.mean(scores["identity"]))
        rows.append((column, len(scores["identity"]), r_n,
                     *[float(np.mean(scores[k])) / r_n if scores[k] else float("nan")
                       for k in ("floor", "gt_delta", "transfer_gt_seg", "transfer_pipeline")]))
        print(column, rows[-1], f"{time.time() - start:.0f}s", file=sys.stderr)
    header = ("| column | tuples | r_N (mean Chamfer C->D) | floor (D resampled) | GT delta back-projected | "
              "transfer, GT segmentation | transfer, full pipeline | Identity |\n|---|---|---|---|---|---|---|---|\n")
    lines = [f"| {c} | {n} | {r:.4f} | {f:.3f} | {g:.3f} | {tg:.3f} | {tp:.3f} | 1.000 |" for c, n, r, f, g, tg, tp in rows]
    note = (f"\nChamfer (symmetric mean NN distance, not squared) of {args.points}-point clouds divided by r_N; "
            f"editor {args.editor}; lower is better, Identity = 1 by definition; "
            + ("every cloud in its own unit frame (`--frames own`).\n" if args.frames == "own" else "in C's frame.\n"))
    if args.print_only:
        print(header + "\n".join(lines) + "\n" + note)
        return
    append_result("Pipeline: edited clouds vs target clouds (synthetic test tuples)" + (f" ({args.label})" if args.label else ""),
                  "python " + " ".join(["benchmarks/pipeline_accuracy.py", *(argv or sys.argv[1:])]),
                  header + "\n".join(lines) + "\n" + note)


if __name__ == "__main__":
    main()
