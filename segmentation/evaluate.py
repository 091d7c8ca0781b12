"""Evaluate the segmenter on randomised clouds of a ``structedit synth`` folder's test split.

``structedit evaluate --task segment --data DIR --json OUT [--limit N] [--model PATH]`` writes
``{"miou", "map", "geo", "st", ...}``: PartNet's semantic mIoU and mAP@0.5 (``metrics``) on the
points of each cloud, and the mean ``geo_distance`` / ``struct_distance`` from the true tree (moved
into the cloud's frame) to the recovered one (``miou_uncalibrated``: the mIoU without the checkpoint's
class offsets). Test clouds have the training randomisation
(``CloudConfig`` defaults, no anisotropic stretch) at ``--points`` points; shape i uses the random
stream ``(seed, i)``, so a run is reproducible. ``--limit`` picks shapes round-robin over the kinds
from a seeded permutation of each kind's test ids.
"""
from __future__ import annotations

from structedit.errors import InputError

import argparse
import json
import math
from typing import Sequence

import numpy as np

from .clouds import CloudConfig, leaf_classes, make_cloud, transform_shape


def build_parser() -> argparse.ArgumentParser:
    from structedit.cli_util import add_alias, add_device_option, make_parser

    p = make_parser("structedit evaluate --task segment", __doc__.splitlines()[0])
    p.add_argument("--task", default="segment", help="accepted and ignored (the dispatcher's argument)")
    p.add_argument("--data", required=True, help="a `structedit synth` folder")
    p.add_argument("--json", required=True, help="output JSON file")
    p.add_argument("--limit", type=int, default=300, help="number of test shapes")
    p.add_argument("--segmenter", default="segmenter", help="segmenter weights: bundled name or path")
    add_alias(p, "--model", "--segmenter")
    p.add_argument("--points", type=int, default=4096, help="points per test cloud")
    p.add_argument("--yaw", choices=("search", "given"), default="search",
                   help="search the clouds' yaw (as `segment` does) or segment them as given (within the training yaws)")
    p.add_argument("--seed", type=int, default=0, help="seed of the shapes' pick and of the clouds")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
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
                      keep_covered: bool = False):
    """Randomised clouds of a split's entries (the evaluation's, and ``segmentation.calibrate``'s on the
    train split): yields (kind, cloud, true shape moved into the cloud's frame) per entry; entry i
    samples its cloud from the random stream ``(seed, i)`` (``keep_covered``: see ``CloudConfig``)."""
    cfg = CloudConfig(n_points=points, keep_covered=keep_covered)
    for i, (kind, shape_id) in enumerate(entries):
        shape = dataset.load(kind, shape_id)
        cloud = make_cloud(shape, np.random.default_rng([seed, i]), cfg)
        yield kind, cloud, transform_shape(shape, cloud.transform)


def evaluate_segmenter(segmenter, dataset, entries: list[tuple[str, str]], points: int = 4096, seed: int = 0,
                       progress: bool = True, search_yaw: bool = True) -> dict:
    """Metrics of ``segmenter`` over the clouds of ``entries`` (see the module docstring); with
    ``search_yaw`` False the clouds are segmented as given (``segment(yaw=0)``)."""
    from tqdm import tqdm

    from structedit.distances import geo_distance, struct_distance

    from .metrics import InstanceAP, SemanticIoU

    classes = leaf_classes(dataset.taxonomy)
    class_of_sem = {dataset.taxonomy.id(p): c + 1 for c, p in enumerate(classes)}
    sem_iou, raw_iou, inst_ap = SemanticIoU(len(classes)), SemanticIoU(len(classes)), InstanceAP(len(classes))
    geo, st, per_kind = [], [], {}
    clouds = randomised_clouds(dataset, entries, points, seed)
    for i, (kind, cloud, truth) in enumerate(tqdm(clouds, total=len(entries), desc="segment", disable=not progress,
                                                  mininterval=10)):
        result = segmenter.segment(cloud.points, seed=i, yaw=None if search_yaw else 0.0)
        pred_class = np.array([class_of_sem[s] for s in result.semantic])
        sem_iou.update(pred_class, cloud.semantic)
        raw_iou.update(result.semantic_prob.argmax(axis=1) + 1, cloud.semantic)  # without the class offsets
        leaf_cls = np.array([class_of_sem[truth.taxonomy.id(p)] for p, q in result.shape.walk() if q.is_leaf])
        gt_ids = np.unique(cloud.leaf[cloud.leaf >= 0])
        true_cls = np.array([class_of_sem[truth.taxonomy.id(p)] for p, q in truth.walk() if q.is_leaf])
        inst_ap.update(result.instance[None] == np.arange(len(leaf_cls))[:, None], leaf_cls, result.confidence,
                       cloud.leaf[None] == gt_ids[:, None], true_cls[gt_ids], cloud.semantic == 0)
        geo.append(geo_distance(truth, result.shape))
        st.append(struct_distance(truth, result.shape))
        per_kind.setdefault(kind, []).append((geo[-1], st[-1]))

    def clean(values):
        return {c.rsplit("/", 1)[-1]: (None if math.isnan(v) else float(v)) for c, v in zip(classes, values)}

    return {
        "miou": sem_iou.miou(), "miou_uncalibrated": raw_iou.miou(), "map": inst_ap.map(),
        "geo": float(np.mean(geo)), "st": float(np.mean(st)),
        "n": len(entries), "points": points, "seed": seed,
        "per_class_iou": clean(sem_iou.per_class()), "per_class_ap": clean(inst_ap.per_class()),
        "per_kind": {k: {"n": len(v), "geo": float(np.mean([g for g, _ in v])), "st": float(np.mean([s for _, s in v]))}
                     for k, v in per_kind.items()},
    }


def main(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(list(argv))
    import torch

    from structedit.atomic import atomic_write_text
    from structedit.cli_util import resolve_device
    from structedit.datasets import SynthDataset

    from .segmenter import PartSegmenter

    if args.limit < 1 or args.points < 16:
        raise InputError("--limit must be positive and --points at least 16")
    device = resolve_device(args.device)
    torch.set_num_threads(args.threads)
    dataset = SynthDataset(args.data, "test")
    entries = pick_entries(dataset, args.limit, args.seed)
    if not entries:
        raise InputError(f"{args.data}: the test split is empty")
    segmenter = PartSegmenter.from_pretrained(args.segmenter).to(device)
    result = evaluate_segmenter(segmenter, dataset, entries, args.points, args.seed, search_yaw=args.yaw == "search")
    result["model"] = args.segmenter
    result["yaw"] = args.yaw
    atomic_write_text(args.json, json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: result[k] for k in ("miou", "map", "geo", "st", "n")}))
    return 0
