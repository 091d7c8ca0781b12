"""Which of a cloud's two opposite sides is its front: a linear model on how its points lie in depth.

A cabinet's front and back are both large flat panels. The segmenter was trained on clouds that
face its front within +-45 degrees, so it reads whichever side faces it as doors and drawers: a
cabinet turned half a turn gets its back panel called a door and its doors a back panel. The yaw
search lines the footprint up and keeps the long side to the front (``segmenter.find_yaw``), which
leaves two candidates half a turn apart, and the network's certainty barely tells them apart (the
right one of a real cabinet's pair 60% of the time, test split). The cues are in the geometry:
handles stand out of the front, doors and drawers leave gaps between them, a back panel is one
sheet, shelves and drawer boxes sit behind the front.

``depth_features`` (F,) describes a cloud in one candidate frame (z the depth axis): histograms of
the depth, coarse and fine near each face, how each face's slab covers a grid (its gaps), and the
depth profile of four height bands. ``FrontModel`` holds per category a weight vector w (F,) of a
logistic regression without intercept on the feature difference of a turn and its half-turned copy,
fitted on train-split clouds whose front is known (``fit_front``): the turn a is the front rather
than b when ``w . (f(a) - f(b)) > 0``. It needs no network, so it does not change when the
segmenter is retrained.

``python -m segmentation.front --data DIR --segmenter IN --out OUT [--categories storage_furniture]
[--clouds 2000]`` fits it on a StructureNet folder's TRAIN split (clouds as
``evaluate.randomised_clouds`` makes them, ``--points-from`` as the training's) and writes a copy
of the segmenter IN that carries it (``front_weights``); IN is never overwritten.
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Sequence

import numpy as np

from structedit.errors import InputError

from .pairwise_fit import FOLDS, fit_pairwise

FRONT_POINTS = 4096  # points the features are computed on (a seeded subsample of a larger cloud)


def depth_features(points: np.ndarray) -> np.ndarray:
    """points: (N, 3) a cloud in a candidate frame, y up, z the depth axis -> (F,) features (shares
    of the points or of grid cells: independent of scale and position; the gaps depend on the
    density, so the model sees ``FRONT_POINTS`` points, ``subsample``)."""
    low, high = points.min(axis=0), points.max(axis=0)
    q = (points - low) / np.maximum(high - low, 1e-9)  # (N, 3) in the unit box
    x, y, z = q.T
    n = len(q)
    parts = [np.histogram(z, 20, (0, 1))[0] / n,                   # depth, coarse
             np.histogram(z, 20, (0.85, 1))[0] / n, np.histogram(z, 20, (0, 0.15))[0] / n]  # near each face
    for slab in (z > 0.9, z > 0.97, z < 0.1, z < 0.03):  # each face's slab: where it has points
        cells = np.histogram2d(x[slab], y[slab], 6, [[0, 1], [0, 1]])[0].ravel()
        parts += [cells / n, [(cells > 0).mean()]]
    for slab in (z > 0.9, z < 0.1):  # its gaps on a fine grid: empty cells, columns and rows with one
        cells = np.histogram2d(x[slab], y[slab], 16, [[0, 1], [0, 1]])[0]
        total = max(int(slab.sum()), 1)
        parts += [[(cells == 0).mean(), (cells == 0).any(axis=0).mean(), (cells == 0).any(axis=1).mean()],
                  np.sort(cells.sum(axis=0)) / total, np.sort(cells.sum(axis=1)) / total]
    for band in range(4):  # the depth profile of each quarter of the height
        inside = (y >= band / 4) & (y < (band + 1) / 4)
        parts.append(np.histogram(z[inside], 8, (0, 1))[0] / max(int(inside.sum()), 1))
    return np.concatenate([np.asarray(p, dtype=np.float64) for p in parts])


def subsample(points: np.ndarray, seed: int = 0) -> np.ndarray:
    """(N, 3) -> at most ``FRONT_POINTS`` of them, seeded."""
    if len(points) <= FRONT_POINTS:
        return points
    return points[np.random.default_rng(seed).choice(len(points), FRONT_POINTS, replace=False)]


class FrontModel:
    """weights: {category: (F,) logistic-regression weights on ``depth_features`` differences}."""

    def __init__(self, weights: dict[str, np.ndarray]):
        self.weights = {c: np.asarray(w, dtype=np.float64) for c, w in weights.items()}

    def __contains__(self, category: str) -> bool:
        return category in self.weights

    def margin(self, category: str, front: np.ndarray, back: np.ndarray) -> float:
        """front, back: (N, 3) the same cloud in two frames half a turn apart -> > 0 when the first
        faces the front."""
        return float(self.weights[category] @ (depth_features(front) - depth_features(back)))


def pair_differences(features: Sequence[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """[(f(front) (F,), f(back) (F,))] -> (X (2M, F), y (2M,)): each pair both ways round."""
    X = np.concatenate([[f - b, b - f] for f, b in features])
    y = np.tile([1, 0], len(features))
    return X, y


def fit_front(features: Sequence[tuple[np.ndarray, np.ndarray]], seed: int = 0) -> tuple[np.ndarray, float, float]:
    """``pairwise_fit.fit_pairwise`` on ``pair_differences`` -> (weights (F,), C, the cross-validated
    share of clouds whose front it finds)."""
    return fit_pairwise(features, pair_differences, lambda w, pair: float(w @ (pair[0] - pair[1])) > 0, seed)


def true_front(points: np.ndarray, transform_yaw: float) -> tuple[np.ndarray, int]:
    """A cloud (N, 3) turned by ``transform_yaw`` from its shape's frame -> the yaw search's four
    footprint-aligned candidate yaws (4,) and the index of the one nearest the shape's frame."""
    from .orientation import footprint_yaw

    yaws = footprint_yaw(points) + np.arange(4) * (np.pi / 2)
    return yaws, int(np.abs(np.angle(np.exp(1j * (yaws + transform_yaw)))).argmin())


def front_pair(points: np.ndarray, transform_yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """A training cloud (N, 3) turned by ``transform_yaw`` from its shape's frame -> (f(front),
    f(back)): the features in the candidate of ``true_front`` and in its half-turned copy (as the
    yaw search sees the two)."""
    from .clouds import normalize_points
    from .orientation import yaw_matrix

    yaws, right = true_front(points, transform_yaw)
    turned = [normalize_points(points @ yaw_matrix(y).T)[0] for y in (yaws[right], yaws[right] + np.pi)]
    return depth_features(turned[0]), depth_features(turned[1])


def build_parser() -> argparse.ArgumentParser:
    from structedit.cli_util import add_alias, add_device_option, make_parser, seed_value

    p = make_parser("python -m segmentation.front", __doc__.splitlines()[0])
    p.add_argument("--data", required=True, help="a StructureNet folder (train split)")
    p.add_argument("--points-from", choices=("boxes", "geo", "auto"), default="auto",
                   help="clouds on the part boxes, the <cat>_geo point sets, or (auto) those where a shape has them")
    p.add_argument("--segmenter", default="furniture_segmenter", help="the segmenter to copy: bundled name or path")
    add_alias(p, "--model", "--segmenter")
    p.add_argument("--out", required=True, help="the copy with the front model (never the input file)")
    p.add_argument("--categories", nargs="+", default=["storage_furniture"],
                   help="root labels to fit a front model for")
    p.add_argument("--clouds", type=int, default=2000, help="train-split clouds per category")
    p.add_argument("--seed", type=seed_value, default=0, help="seed of the shapes' pick, the clouds and the folds")
    add_device_option(p)
    return p


def main(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(list(argv))
    from tqdm import tqdm

    from structedit.provenance import command_line, invocation, parent_record, run_record

    from .evaluate import randomised_clouds
    from .label_space import load_split
    from .segmenter import PartSegmenter, resolve_weights

    if args.clouds < FOLDS:
        raise InputError(f"--clouds must be at least {FOLDS}")
    from structedit.cli_util import check_outside, check_weights_output, resolve_device

    check_outside(args.data, out=args.out)
    device = resolve_device(args.device)  # a bad --device fails before any file is read
    source, out = resolve_weights(args.segmenter).resolve(), Path(args.out)
    if out.exists() and out.resolve() == source:
        raise InputError(f"--out {out} is the input checkpoint; write the copy elsewhere")
    check_weights_output(out=args.out)
    segmenter = PartSegmenter.from_pretrained(source).to(device)
    dataset = load_split(args.data, "train")
    kinds = {dataset.load(kind, dataset.ids(kind)[0]).root.label: kind for kind in dataset.kinds if dataset.ids(kind)}
    missing = [c for c in args.categories if c not in kinds or c not in segmenter.label_space.categories]
    if missing:
        raise InputError(f"{args.data}: no train shapes of {', '.join(missing)} that the segmenter knows")
    weights, report = dict(segmenter.front.weights) if segmenter.front else {}, []
    for category in args.categories:
        kind = kinds[category]
        ids = np.random.default_rng(args.seed).permutation(dataset.ids(kind))[:args.clouds]
        if len(ids) < 2:
            raise InputError(f"{args.data}: {len(ids)} train {category} shape; the fit needs at least 2")
        clouds = randomised_clouds(dataset, [(kind, i) for i in ids], FRONT_POINTS, args.seed, source=args.points_from)
        features = [front_pair(cloud.points, cloud.transform.yaw)
                    for _, cloud, _ in tqdm(clouds, total=len(ids), desc=category, mininterval=10)]
        weights[category], C, accuracy = fit_front(features, args.seed)
        report.append(f"{category}: {len(ids)} clouds, C {C:g}, front found {accuracy:.3f} (cross-validated)")
    segmenter.front = FrontModel(weights)
    provenance = run_record(data=args.data, split="train", seed=args.seed, steps=0,
                            schedule="none: a logistic regression on depth features, the weights are the parent's",
                            invocations=[invocation(command_line("python -m segmentation.front", argv), 0)],
                            parent=parent_record(source), clouds=args.clouds)
    segmenter.save_pretrained(out, provenance=provenance)
    print("; ".join(report) + f"; wrote {out}")
    return 0


if __name__ == "__main__":
    import sys

    from structedit.cli_util import run_cli

    sys.exit(run_cli("segmentation.front", main))
