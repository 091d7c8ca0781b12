"""Evaluate the segmenter on randomised clouds of a dataset's test split.

``structedit evaluate --task segment --data DIR --json OUT [--limit N] [--model PATH]`` (DIR: a
``structedit synth`` folder, a StructureNet folder or PartNet's ``ins_seg_h5``; ``--model auto``, the
default, takes the bundled segmenter that knows the folder's taxonomies,
``segmentation.routing.segmenter_for_taxonomies``: the chair segmenter for the synthetic chairs,
sofas and stools, the furniture segmenter for PartNet's vocabulary) writes
``{"miou", "map", "geo", "st", ...}``: PartNet's semantic mIoU and mAP@0.5 (``metrics``) on the
points of each cloud, and the mean ``geo_distance`` / ``struct_distance`` from the true tree (moved
into the cloud's frame) to the recovered one (``miou_uncalibrated``: the mIoU without the checkpoint's
class offsets; ``accuracy``: the share of points given their true class; ``part_miou`` and
``part_accuracy``: the same for the label of each point's recovered part, what an edit works on; ``miou_ci``,
``part_miou_ci``, ``map_ci`` and ``st_ci``: bootstrap 95% intervals over the clouds, ``--bootstrap`` draws). With several categories,
each category's entry averages the IoU over its own classes only (PartNet's per-category mIoU; a
cloud taken for another category scores 0 on its true classes). Test clouds have the training randomisation
(``CloudConfig`` defaults, no anisotropic stretch) at ``--points`` points; shape i uses the random
stream ``(seed, i)``, so a run is reproducible. ``--limit`` picks shapes round-robin over the kinds
from a seeded permutation of each kind's test ids.
"""
from __future__ import annotations

from structedit.errors import InputError

import argparse
import json
import math
from pathlib import Path
from typing import Sequence

import numpy as np

from .clouds import CloudConfig, transform_shape
from .geo_clouds import SOURCES, dataset_cloud


def build_parser() -> argparse.ArgumentParser:
    from structedit.cli_util import add_alias, add_device_option, make_parser, positive_int, seed_value

    p = make_parser("structedit evaluate --task segment", __doc__.splitlines()[0])
    p.add_argument("--task", default="segment", help="accepted and ignored (the dispatcher's argument)")
    p.add_argument("--data", required=True,
                   help="a `structedit synth` folder or a StructureNet folder (<cat>_hier; test split)")
    p.add_argument("--json", required=True, help="output JSON file")
    p.add_argument("--limit", type=int, default=300, help="number of test shapes")
    p.add_argument("--segmenter", default="auto",
                   help="segmenter weights: bundled name or path; auto: the bundled one that knows the data's labels")
    add_alias(p, "--model", "--segmenter")
    p.add_argument("--points", type=int, default=4096, help="points per test cloud")
    p.add_argument("--yaw", choices=("search", "given"), default="search",
                   help="search the clouds' yaw (as `segment` does) or segment them as given (within the training yaws)")
    p.add_argument("--points-from", choices=SOURCES, default="boxes",
                   help="sample test clouds on the part boxes, on a StructureNet folder's <cat>_geo point sets, "
                        "or (auto) on the point sets where a shape has them, its boxes elsewhere")
    p.add_argument("--seed", type=seed_value, default=0, help="seed of the shapes' pick and of the clouds")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--bootstrap", type=positive_int, default=1000,
                   help="bootstrap resamples of the clouds for the 95%% intervals (*_ci)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_device_option(p)
    return p


def pick_entries(dataset, limit: int, seed: int) -> list[tuple[str, str]]:
    """``limit`` (kind, id) pairs: a seeded permutation per kind, taken round-robin over the kinds."""
    rng = np.random.default_rng(seed)
    per_kind = [[(k, dataset.ids(k)[j]) for j in rng.permutation(len(dataset.ids(k)))] for k in dataset.kinds]
    picked = []
    for row in range(max(map(len, per_kind), default=0)):
        picked += [ids[row] for ids in per_kind if row < len(ids)]
    return picked[:limit]


def randomised_clouds(dataset, entries: list[tuple[str, str]], points: int = 4096, seed: int = 0,
                      keep_covered: bool = False, source: str = "boxes"):
    """Randomised clouds of a split's entries (the evaluation's, and ``segmentation.calibrate``'s on the
    train split): yields (kind, cloud, true shape moved into the cloud's frame) per entry; entry i
    samples its cloud from the random stream ``(seed, i)`` (``keep_covered``: see ``CloudConfig``;
    ``source``: on the part boxes or from the ``<cat>_geo`` point sets, ``geo_clouds.dataset_cloud``)."""
    cfg = CloudConfig(n_points=points, keep_covered=keep_covered)
    for i, (kind, shape_id) in enumerate(entries):
        shape, cloud = dataset_cloud(dataset, kind, shape_id, np.random.default_rng([seed, i]), cfg, source)
        yield kind, cloud, transform_shape(shape, cloud.transform)


def evaluate_segmenter(segmenter, dataset, entries: list[tuple[str, str]], points: int = 4096, seed: int = 0,
                       progress: bool = True, search_yaw: bool = True, source: str = "boxes",
                       resamples: int = 1000) -> dict:
    """Metrics of ``segmenter`` over the clouds of ``entries`` (see the module docstring); with
    ``search_yaw`` False the clouds are segmented as given (``segment(yaw=0)``); ``source``: see
    ``randomised_clouds``; ``resamples``: bootstrap draws of the intervals."""
    clouds = randomised_clouds(dataset, entries, points, seed, source=source)
    return {**evaluate_clouds(segmenter, clouds, len(entries), progress, search_yaw, resamples, seed),
            "points": points, "seed": seed}


def part_classes(result, index: dict[str, int]) -> np.ndarray:
    """A ``SegmentationResult`` -> (N,) the class (``index``: leaf path -> class + 1, 0 none) of
    the recovered part each point belongs to."""
    return np.array([index.get(path, 0) for path, _ in result.shape.walk()])[result.point_part]


def evaluate_clouds(segmenter, clouds, total: int, progress: bool = True, search_yaw: bool = True,
                    resamples: int = 1000, seed: int = 0) -> dict:
    """``evaluate_segmenter``'s metrics over ``total`` labelled clouds: an iterable of (kind, cloud,
    true shape in the cloud's frame), the cloud with ``points`` (N, 3) and ``leaf`` (N,) (index into
    the true shape's leaves, -1 none), as ``randomised_clouds`` yields them. ``*_ci``: bootstrap 95%
    intervals over the clouds (``resamples`` draws seeded by ``seed``)."""
    from tqdm import tqdm

    from structedit.distances import geo_distance, struct_distance

    from .metrics import InstanceAP, SemanticIoU, mean_interval

    space = segmenter.label_space
    classes, index = space.classes, {p: c + 1 for c, p in enumerate(space.classes)}
    sem_iou, raw_iou, inst_ap = SemanticIoU(len(classes)), SemanticIoU(len(classes)), InstanceAP(len(classes))
    part_label_iou = SemanticIoU(len(classes))  # the label of each point's recovered part against its truth
    geo, st, per_kind = [], [], {}
    for i, (kind, cloud, truth) in enumerate(tqdm(clouds, total=total, desc="segment", disable=not progress,
                                                  mininterval=10)):
        if truth.taxonomy not in space.taxonomies:
            raise InputError(f"the segmenter knows the taxonomies {', '.join(t.name for t in space.taxonomies)}, "
                             f"not {truth.taxonomy.name} of the {kind} shapes (--segmenter auto picks one that does)")
        result = segmenter.segment(cloud.points, seed=i, yaw=None if search_yaw else 0.0)
        true_cls = space.shape_classes(truth)  # (L,) class of each true leaf
        semantic = np.where(cloud.leaf >= 0, true_cls[cloud.leaf.clip(0)], 0)
        pred_class = segmenter.calibrated_classes(result.semantic_prob) + 1
        raw_class = result.semantic_prob.argmax(axis=1) + 1  # without the class offsets
        leaf_cls = np.array([index[p] for p, q in result.shape.walk() if q.is_leaf])
        part_cls = part_classes(result, index)
        gt_ids = np.unique(cloud.leaf[cloud.leaf >= 0])
        mine = per_kind.setdefault(kind, {"iou": SemanticIoU(len(classes)), "ap": InstanceAP(len(classes)),
                                          "part_iou": SemanticIoU(len(classes)),
                                          "geo": [], "st": [], "category": [], "root": truth.root.label})
        for iou, part_iou, ap in ((sem_iou, part_label_iou, inst_ap), (mine["iou"], mine["part_iou"], mine["ap"])):
            iou.update(pred_class, semantic)
            part_iou.update(part_cls, semantic)
            ap.update(result.instance[None] == np.arange(len(leaf_cls))[:, None], leaf_cls, result.confidence,
                      cloud.leaf[None] == gt_ids[:, None], true_cls[gt_ids], semantic == 0)
        raw_iou.update(raw_class, semantic)
        geo.append(geo_distance(truth, result.shape) if result.shape.taxonomy == truth.taxonomy else math.nan)
        st.append(struct_distance(truth, result.shape) if result.shape.taxonomy == truth.taxonomy else math.nan)
        mine["geo"].append(geo[-1])
        mine["st"].append(st[-1])
        mine["category"].append(result.shape.root.label == truth.root.label)

    def clean(values):
        return {c: (None if math.isnan(v) else float(v)) for c, v in zip(classes, values)}

    def summary(v: dict) -> dict:
        """A kind's numbers; geo and st over the clouds whose category was right."""
        right = [k for k, ok in enumerate(v["category"]) if ok]
        mean = lambda xs: float(np.mean([xs[k] for k in right])) if right else None
        within = space.class_range(v["root"]) if v["root"] in space.categories else None
        return {"n": len(v["category"]), "category_accuracy": float(np.mean(v["category"])),
                "miou": v["iou"].miou(within), "miou_ci": v["iou"].miou_interval(within, resamples, seed),
                "accuracy": v["iou"].accuracy(), "map": v["ap"].map(), "map_ci": v["ap"].map_interval(resamples, seed),
                "part_miou": v["part_iou"].miou(within),
                "part_miou_ci": v["part_iou"].miou_interval(within, resamples, seed),
                "part_accuracy": v["part_iou"].accuracy(),
                "geo": mean(v["geo"]), "st": mean(v["st"]),
                "st_ci": mean_interval([v["st"][k] for k in right], resamples, seed),
                "st_per_cloud": [float(v["st"][k]) for k in right]}

    right = ~np.isnan(st)
    return {
        "miou": sem_iou.miou(), "miou_ci": sem_iou.miou_interval(None, resamples, seed),
        "miou_uncalibrated": raw_iou.miou(), "accuracy": sem_iou.accuracy(),
        "part_miou": part_label_iou.miou(), "part_miou_ci": part_label_iou.miou_interval(None, resamples, seed),
        "part_accuracy": part_label_iou.accuracy(),
        "map": inst_ap.map(), "map_ci": inst_ap.map_interval(resamples, seed),
        "geo": float(np.mean(np.asarray(geo)[right])), "st": float(np.mean(np.asarray(st)[right])),
        "st_ci": mean_interval(np.asarray(st)[right], resamples, seed),
        "category_accuracy": float(right.mean()), "n": len(geo),
        "per_class_iou": clean(sem_iou.per_class()), "per_class_ap": clean(inst_ap.per_class()),
        "per_kind": {k: summary(v) for k, v in per_kind.items()},  # by folder (synthetic: chair, sofa, stool)
        **({v["root"]: summary(v) for v in per_kind.values()} if len(space.categories) > 1 else {}),
    }


def main(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(list(argv))
    import torch

    from structedit.atomic import atomic_write_text
    from structedit.cli_util import check_outside, check_spares_inputs, resolve_device
    from .label_space import load_split
    from .routing import AUTO, segmenter_for_taxonomies
    from .segmenter import PartSegmenter

    check_outside(args.data, json=args.json)
    check_spares_inputs([args.segmenter] if Path(args.segmenter).is_file() else [], json=args.json)
    if args.limit < 1 or args.points < 16:
        raise InputError("--limit must be positive and --points at least 16")
    device = resolve_device(args.device)
    torch.set_num_threads(args.threads)
    dataset = load_split(args.data, "test")
    entries = pick_entries(dataset, args.limit, args.seed)
    weights = args.segmenter
    if weights == AUTO:
        weights, segmenter = segmenter_for_taxonomies({dataset.load(k, dataset.ids(k)[0]).taxonomy.name
                                                       for k in dataset.kinds})
    else:
        segmenter = PartSegmenter.from_pretrained(weights)
    segmenter = segmenter.to(device)
    result = evaluate_segmenter(segmenter, dataset, entries, args.points, args.seed, progress=not args.quiet,
                                search_yaw=args.yaw == "search", source=args.points_from, resamples=args.bootstrap)
    result["model"] = weights
    result["yaw"] = args.yaw
    result["points_from"] = args.points_from
    result = without_nan(result)
    atomic_write_text(args.json, json.dumps(result, indent=2, allow_nan=False) + "\n")
    print(json.dumps({k: result[k] for k in ("miou", "miou_ci", "map", "map_ci", "geo", "st", "st_ci", "n")}))
    return 0


def without_nan(value):
    """``value`` (nested dicts, lists, numbers) with NaN and infinite numbers as None: JSON has neither
    (a mean over no clouds, e.g. the structure distance of a category no cloud was taken for)."""
    if isinstance(value, dict):
        return {k: without_nan(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [without_nan(v) for v in value]
    return None if isinstance(value, float) and not math.isfinite(value) else value


if __name__ == "__main__":
    import sys

    from structedit.cli_util import run_cli

    sys.exit(run_cli("structedit evaluate --task segment", main))
