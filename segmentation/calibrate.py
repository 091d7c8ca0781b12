"""Per-class offsets of the semantic log-probabilities, fitted for mIoU on train-split clouds.

``python -m segmentation.calibrate --data DIR --model IN --out OUT [--clouds 150] [--net-points N]
[--centres SA1 SA2] [--k SA1 SA2]`` takes ``PartSegmenter.segment``'s semantic probabilities
(``semantic_probabilities``: the network passes without the instances) on randomised clouds of a
``structedit synth``, StructureNet or PartNet ins_seg_h5 folder's TRAIN split (never its test split;
the evaluation's randomisation, ``evaluate.randomised_clouds``), fits ``fit_class_offsets`` to their points and writes a copy of
the IN checkpoint that carries the offsets (``class_offsets``) and its provenance (the
calibration's command, data fingerprint and seed, with IN's own record as its parent) and the
label space counted on the data (hierarchy rules and wide categories, ``label_space``: the same
data as the training's, so only what a newer counting adds can change); IN is never overwritten.
``--net-points``, ``--centres`` and ``--k`` first set the points per network pass and the sizes of
the set abstractions (they do not change the weights; the copy's config carries them).
``PartSegmenter`` adds the offsets to the log of its averaged semantic probabilities before the
argmax of its ``semantic`` output; the instances do not use them.

Why: cross-entropy training ranks a point's classes by probability, which favours the classes with
many points, while mIoU weighs every class alike (a thin bar's few points count as much as the
seat's many). On the 300 test clouds of ``structedit evaluate --task segment`` the offsets raised
the bundled network's mIoU 0.9143 -> 0.9184 (mAP and struct_distance are unchanged: the instances
do not use them). Smoothing the probabilities over each point's 8-32 nearest neighbours, or giving
points their instance's label, lowered mIoU on train-split clouds (0.911 -> 0.899 / 0.886).
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Sequence

import numpy as np

from structedit.errors import InputError

STEPS = (-0.6, -0.3, -0.15, 0.15, 0.3, 0.6)  # the moves of one offset tried per round
ROUNDS = 4


def fit_class_offsets(log_prob: np.ndarray, gt: np.ndarray, steps: Sequence[float] = STEPS,
                      rounds: int = ROUNDS) -> tuple[np.ndarray, float, float]:
    """Coordinate ascent on mIoU of ``argmax(log_prob + offsets)``.

    log_prob: (N, C) log-probabilities of classes 1..C; gt: (N,) true classes 0..C (0 = other,
    ignored). Each round tries every step on every class's offset in turn and keeps a move that
    raises mIoU. Returns (offsets (C,), mIoU before, mIoU after). A trial moves one class's offset,
    so each point's prediction is that class or the best of the others: the best and second-best
    class per point (recomputed for each class and after each kept move) give every trial's argmax in O(N), not O(NC).
    """
    from .metrics import SemanticIoU

    keep = gt > 0
    log_prob, gt = log_prob[keep], gt[keep]
    num_classes = log_prob.shape[1]
    rows = np.arange(len(gt))
    offsets = np.zeros(num_classes)

    def score(pred: np.ndarray) -> float:
        metric = SemanticIoU(num_classes)
        metric.update(pred + 1, gt)
        return metric.miou()

    def leaders(o: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(N,) each point's best class and value under offsets o, and its second-best class and value."""
        shifted = log_prob + o
        first = shifted.argmax(axis=1)
        first_value = shifted[rows, first]
        shifted[rows, first] = -np.inf
        second = shifted.argmax(axis=1)
        return first, first_value, second, shifted[rows, second]

    def rivals(c: int, o: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N,) each point's best class but c under offsets o, and its value."""
        first, first_value, second, second_value = leaders(o)
        is_first = first == c
        return np.where(is_first, second, first), np.where(is_first, second_value, first_value)

    start = best = score(leaders(offsets)[0])
    for _ in range(rounds):
        for c in range(num_classes):
            other, other_value = rivals(c, offsets)
            for step in steps:
                value_c = log_prob[:, c] + offsets[c] + step
                wins = (value_c > other_value) | ((value_c == other_value) & (c < other))  # argmax: lowest index on ties
                value = score(np.where(wins, c, other))
                if value > best + 1e-6:
                    best = value
                    offsets = offsets.copy()
                    offsets[c] += step
                    other, other_value = rivals(c, offsets)
    return offsets, start, best


def build_parser() -> argparse.ArgumentParser:
    from structedit.cli_util import add_alias, add_device_option, make_parser, seed_value

    p = make_parser("python -m segmentation.calibrate", __doc__.splitlines()[0])
    p.add_argument("--data", required=True,
                   help="the training data (a `structedit synth`, StructureNet or ins_seg_h5 folder; train split)")
    p.add_argument("--segmenter", default="segmenter", help="segmenter weights to calibrate: bundled name or path")
    add_alias(p, "--model", "--segmenter")
    p.add_argument("--out", required=True, help="the calibrated copy (never the input file)")
    p.add_argument("--clouds", type=int, default=150, help="train-split clouds to fit on")
    p.add_argument("--points", type=int, default=4096, help="points per cloud")
    p.add_argument("--seed", type=seed_value, default=1, help="seed of the shapes' pick and of the clouds")
    p.add_argument("--net-points", type=int, default=None,
                   help="points the network sees per pass (default: the checkpoint's)")
    p.add_argument("--centres", type=int, nargs=2, default=None, metavar=("SA1", "SA2"),
                   help="inference centres of the two set abstractions (default: the checkpoint's)")
    p.add_argument("--k", type=int, nargs=2, default=None, metavar=("SA1", "SA2"),
                   help="inference neighbours per centre (default: the checkpoint's)")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    add_device_option(p)
    return p


def main(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(list(argv))
    import torch
    from tqdm import tqdm

    from structedit.provenance import command_line, invocation, parent_record, run_record

    from .evaluate import pick_entries, randomised_clouds
    from .label_space import label_space_of, load_split
    from .segmenter import PartSegmenter, resolve_weights

    if args.clouds < 1 or args.points < 16 or (args.net_points is not None and args.net_points < 16):
        raise InputError("--clouds must be positive and --points and --net-points at least 16")
    from structedit.cli_util import check_outside, check_weights_output, resolve_device

    check_outside(args.data, out=args.out)
    device = resolve_device(args.device)  # a bad --device fails before any file is read
    source, out = resolve_weights(args.segmenter).resolve(), Path(args.out)
    if out.exists() and out.resolve() == source:
        raise InputError(f"--out {out} is the input checkpoint; write the calibrated copy elsewhere")
    check_weights_output(out=args.out)
    torch.set_num_threads(args.threads)
    dataset = load_split(args.data, "train")
    entries = pick_entries(dataset, args.clouds, args.seed)
    segmenter = PartSegmenter.from_pretrained(source)
    counted = label_space_of(dataset)  # the data-driven parts of the label space, counted again on the same data
    if counted.classes != segmenter.label_space.classes:
        raise InputError(f"{args.data}: its classes are not the segmenter's (another label space)")
    segmenter.label_space = counted
    if args.net_points or args.centres or args.k:
        segmenter = segmenter.resized(args.net_points, args.centres, args.k)
    segmenter.to(device)
    log_probs, truths = [], []
    clouds = randomised_clouds(dataset, entries, args.points, args.seed)
    for i, (_, cloud, truth) in enumerate(tqdm(clouds, total=len(entries), desc="calibrate", mininterval=10)):
        with np.errstate(divide="ignore"):
            log_probs.append(np.log(segmenter.semantic_probabilities(cloud.points, seed=i)))
        classes = segmenter.label_space.shape_classes(truth)
        truths.append(np.where(cloud.leaf >= 0, classes[cloud.leaf.clip(0)], 0))  # (N,) classes 0..C
    offsets, before, after = fit_class_offsets(np.concatenate(log_probs), np.concatenate(truths))
    segmenter.class_offsets = offsets
    provenance = run_record(data=args.data, split="train", seed=args.seed, steps=0,
                            schedule="none: per-class offsets fitted by a grid search, the weights are the parent's",
                            invocations=[invocation(command_line("python -m segmentation.calibrate", argv), 0)],
                            parent=parent_record(source), clouds=len(entries), points=args.points)
    segmenter.save_pretrained(out, provenance=provenance)
    names = ", ".join(f"{c.rsplit('/', 1)[-1]} {o:+.2f}" for c, o in zip(segmenter.classes, offsets))
    print(f"mIoU on the {len(entries)} calibration clouds {before:.4f} -> {after:.4f}; offsets: {names}; wrote {out}")
    return 0


if __name__ == "__main__":
    import sys

    from structedit.cli_util import run_cli

    sys.exit(run_cli("segmentation.calibrate", main))
