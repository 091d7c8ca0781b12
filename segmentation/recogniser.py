"""Refusing what is not furniture: degenerate clouds, and clouds unlike every training cloud.

Two checks, both before any edit (``--force`` skips them):

1. ``degenerate_reason(points)``: too few distinct points (fewer than ``MIN_DISTINCT``), all points
   in one spot, on a line or in a plane (the principal extents: the second or third below
   ``FLAT_RATIO`` of the first). Pure geometry, no model.
2. ``FurnitureRecogniser``: a distance of the segmenter's global feature of the cloud (the
   max-pooled 512-d feature of its first pass, after the yaw search: ``SegmentationResult.features``)
   to the features of training clouds. Choice: a one-class model, fitted on furniture alone,
   so nothing is tuned to the kinds of non-furniture it is shown: the features are standardised,
   projected on their ``COMPONENTS`` principal axes, and the score is the Mahalanobis distance
   there (whitened PCA) plus the standardised residual off those axes, each divided by its
   mean on the training clouds; a cloud is refused when its score is above the ``QUANTILE``
   of the training clouds' scores times ``MARGIN``. Only the segmenter's own network is used, so
   a recogniser belongs to one segmenter checkpoint (its sha256 is stored and checked).

Fitting (training data only, randomised clouds of a ``structedit synth`` folder's train split,
with other random streams than the segmenter's training, calibration and validation):
``python -m segmentation.recogniser --data /work/data/synth --out segmentation/weights/recogniser.pt``.
The file is a plain dict of tensors and numbers (``torch.load(weights_only=True)``).
"""
from __future__ import annotations

import argparse
import os
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import torch

from structedit.errors import InputError

MIN_DISTINCT = 32  # fewer distinct points than this are not a shape
FLAT_RATIO = 0.01  # a principal extent below this share of the largest: a line or a plane
COMPONENTS = 32  # principal axes of the training features kept
QUANTILE = 0.99  # of the training clouds' scores ...
MARGIN = 1.5  # ... times this is the largest score accepted
DEFAULT_WEIGHTS = "recogniser"
CLOUD_SEED = 31337  # random streams of the fitting clouds (not the segmenter's training, calibration or validation)


class NotFurnitureError(InputError):
    """A cloud the models do not recognise as furniture (``--force`` edits it anyway)."""


def degenerate_reason(points: np.ndarray) -> str | None:
    """points (N, 3) -> why they cannot be a piece of furniture, or None."""
    points = np.asarray(points, dtype=np.float64)
    extent = float(np.ptp(points, axis=0).max()) if len(points) else 0.0
    if extent == 0:
        return "all points lie in one spot (zero extent)"
    distinct = len(np.unique(np.round((points - points.min(axis=0)) / extent, 9), axis=0))
    if distinct < MIN_DISTINCT:
        return f"only {distinct} distinct points (at least {MIN_DISTINCT} are needed)"
    spread = np.sqrt(np.maximum(np.linalg.eigvalsh(np.cov(points.T))[::-1], 0))  # (3,) largest first
    if spread[1] < FLAT_RATIO * spread[0]:
        return "the points lie on a line"
    if spread[2] < FLAT_RATIO * spread[0]:
        return "the points lie in a plane"
    return None


@dataclass
class FurnitureRecogniser:
    """mean, std : (G,) of the training features; axes : (G, COMPONENTS) principal axes of the
    standardised features; variances : (COMPONENTS,); scale_in, scale_out : the training means of
    the distance in and off those axes; threshold : the largest accepted ``score``;
    segmenter_sha256 : the checkpoint the features came from."""

    mean: np.ndarray
    std: np.ndarray
    axes: np.ndarray
    variances: np.ndarray
    scale_in: float
    scale_out: float
    threshold: float
    segmenter_sha256: str = ""

    @classmethod
    def fit(cls, features: np.ndarray, segmenter_sha256: str = "") -> "FurnitureRecogniser":
        """features: (M, G) global features of training clouds."""
        from sklearn.decomposition import PCA

        mean, std = features.mean(axis=0), features.std(axis=0) + 1e-6
        pca = PCA(n_components=min(COMPONENTS, len(features) - 1), random_state=0).fit((features - mean) / std)
        model = cls(mean, std, pca.components_.T, pca.explained_variance_, 1.0, 1.0, np.inf, segmenter_sha256)
        inside, outside = model._distances(features)
        model.scale_in, model.scale_out = float(inside.mean()), float(outside.mean())
        model.threshold = float(np.quantile(model.score(features), QUANTILE) * MARGIN)
        return model

    def _distances(self, features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = (np.atleast_2d(features) - self.mean) / self.std  # (B, G)
        coords = z @ self.axes  # (B, COMPONENTS)
        inside = np.sqrt((coords ** 2 / self.variances).sum(axis=1))
        outside = np.linalg.norm(z - coords @ self.axes.T, axis=1)
        return inside, outside

    def score(self, features: np.ndarray) -> np.ndarray:
        """features: (G,) or (B, G) -> (B,) distance to the training clouds (1: their mean)."""
        inside, outside = self._distances(features)
        return (inside / self.scale_in + outside / self.scale_out) / 2

    def recognises(self, features: np.ndarray) -> bool:
        return bool(self.score(features)[0] <= self.threshold)

    # ----------------------------------------------------------------------------- files

    def save(self, path: str | os.PathLike) -> None:
        from structedit.pretrained import save_checkpoint

        tensors = {k: torch.as_tensor(np.asarray(getattr(self, k), dtype=np.float32))
                   for k in ("mean", "std", "axes", "variances")}
        config = {"scale_in": self.scale_in, "scale_out": self.scale_out, "threshold": self.threshold,
                  "segmenter_sha256": self.segmenter_sha256, "quantile": QUANTILE, "margin": MARGIN}
        save_checkpoint(path, {"format_version": 1, "model_class": "FurnitureRecogniser", "config": config,
                               "model": tensors})

    @classmethod
    def from_pretrained(cls, name_or_path: str | os.PathLike | None = None) -> "FurnitureRecogniser":
        """A path or a bundled name under ``segmentation/weights`` (default ``recogniser``)."""
        from structedit.pretrained import load_checkpoint, resolve_checkpoint

        path = resolve_checkpoint(name_or_path or DEFAULT_WEIGHTS, "segmentation", "recogniser")
        data = load_checkpoint(path, "FurnitureRecogniser")
        arrays = {k: v.double().numpy() for k, v in data["model"].items()}
        c = data["config"]
        return cls(arrays["mean"], arrays["std"], arrays["axes"], arrays["variances"], float(c["scale_in"]),
                   float(c["scale_out"]), float(c["threshold"]), str(c.get("segmenter_sha256", "")))

    def check(self, features: np.ndarray, where: str = "the cloud") -> None:
        """Raise ``NotFurnitureError`` when the features are unlike the training clouds'."""
        if len(features) and not self.recognises(features):
            score = float(self.score(features)[0])
            raise NotFurnitureError(f"{where}: not recognised as furniture (a chair, sofa or stool): its "
                                    f"distance to the training clouds is {score:.2f}, the largest accepted "
                                    f"{self.threshold:.2f}; --force edits it anyway")


def recogniser_for(segmenter_weights: str | os.PathLike | None) -> FurnitureRecogniser | None:
    """The bundled recogniser when it was fitted to these segmenter weights (a name or path;
    None: the bundled ones); otherwise a warning and None (then only degenerate clouds are refused)."""
    import warnings

    from .segmenter import resolve_weights

    try:
        model = FurnitureRecogniser.from_pretrained()
    except FileNotFoundError:
        warnings.warn("no bundled recogniser: clouds are only checked for degenerate shapes", stacklevel=2)
        return None
    if model.segmenter_sha256 != weights_digest(resolve_weights(segmenter_weights)):
        warnings.warn("the bundled recogniser was fitted to other segmenter weights: clouds are only "
                      "checked for degenerate shapes", stacklevel=2)
        return None
    return model


def check_furniture(points: np.ndarray, where: str = "the cloud") -> None:
    """Raise ``NotFurnitureError`` for a degenerate cloud (``degenerate_reason``)."""
    reason = degenerate_reason(points)
    if reason:
        raise NotFurnitureError(f"{where}: {reason}: not a shape the models can edit; --force edits it anyway")


# ------------------------------------------------------------------------------------ fitting


def training_features(segmenter, data: str, clouds: int, points: int = 4096, seed: int = CLOUD_SEED,
                      progress: bool = True) -> np.ndarray:
    """(clouds, G) features of randomised clouds of the train split's shapes, as ``segment`` computes
    them (the yaw searched first); cloud i uses the random stream ``(seed, i)``."""
    from tqdm import tqdm

    from structedit.datasets import SynthDataset

    from .clouds import CloudConfig, make_cloud
    from .evaluate import pick_entries

    dataset = SynthDataset(data, "train")
    entries = pick_entries(dataset, clouds, seed)
    if not entries:
        raise InputError(f"{data}: the train split is empty")
    rows = []
    for i, (kind, shape_id) in enumerate(tqdm(entries, desc="features", disable=not progress, mininterval=10)):
        cloud = make_cloud(dataset.load(kind, shape_id), np.random.default_rng([seed, i]), CloudConfig(n_points=points))
        rows.append(segmenter.features(cloud.points, seed=i))
    return np.stack(rows)


def build_parser() -> argparse.ArgumentParser:
    from structedit.cli_util import add_device_option, make_parser

    p = make_parser("python -m segmentation.recogniser", description="Fit the furniture recogniser on training clouds.")
    p.add_argument("--data", required=True, help="a `structedit synth` folder (its train split is used)")
    p.add_argument("--out", required=True, help="the recogniser file to write (.pt)")
    p.add_argument("--segmenter", default=None, help="segmenter weights (default: the bundled ones)")
    p.add_argument("--clouds", type=int, default=900, help="training clouds to fit on")
    p.add_argument("--points", type=int, default=4096, help="points per cloud")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    add_device_option(p)
    return p


def weights_digest(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a weights file (to tell which segmenter a recogniser belongs to)."""
    import hashlib
    from pathlib import Path

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def main(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(list(argv))
    from structedit.cli_util import resolve_device

    from .segmenter import PartSegmenter, resolve_weights

    if args.clouds < COMPONENTS + 2 or args.points < 256:
        raise InputError(f"--clouds must be at least {COMPONENTS + 2} and --points at least 256")
    torch.set_num_threads(args.threads)
    segmenter = PartSegmenter.from_pretrained(args.segmenter).to(resolve_device(args.device))
    features = training_features(segmenter, args.data, args.clouds, args.points)
    model = FurnitureRecogniser.fit(features, weights_digest(resolve_weights(args.segmenter)))
    model.save(args.out)
    scores = model.score(features)
    print(f"fitted on {len(features)} clouds: training scores median {np.median(scores):.2f}, "
          f"max {scores.max():.2f}; threshold {model.threshold:.2f}; wrote {args.out}")
    return 0


if __name__ == "__main__":
    import sys

    from structedit.cli_util import run_cli

    sys.exit(run_cli("segmentation.recogniser", main))
