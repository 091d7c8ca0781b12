"""Refusing what is not furniture: degenerate clouds, and clouds unlike every training cloud.

Two checks, both before any edit (``--force`` skips them):

1. ``degenerate_reason(points)``: too few distinct points (fewer than ``MIN_DISTINCT``), all points
   in one spot, on a line or in a plane (the principal extents: the second or third below
   ``FLAT_RATIO`` of the first). Pure geometry, no model.
2. ``FurnitureRecogniser``: two one-class models fitted on furniture alone (so nothing is tuned to
   the kinds of non-furniture it is shown), each a distance to the training clouds' features
   (``OneClassModel``: the features standardised, projected on their ``COMPONENTS`` principal
   axes, the Mahalanobis distance there (whitened PCA) plus the standardised residual off those
   axes, each divided by its mean on the training clouds); a cloud is refused when either score
   is above the ``QUANTILE`` of the training clouds' scores times ``MARGIN``:
   - ``network``: the segmenter's global feature of the cloud (the max-pooled 512-d feature of
     its first pass after the yaw search, ``SegmentationResult.features``). Alone it let boxes,
     cylinders, a torus and a car through (they are made of the same flat and round pieces as
     the training shapes; ``benchmarks/refusal.py``, first run), hence
   - ``geometry``: ``shape_descriptor``, where the points are about the up axis: the share of
     points in each (height, radius) cell and how much of the way round the shape is at each
     height (a chair's back covers one side, a box or a cylinder every side), plus its extents.
   The network model belongs to one segmenter checkpoint (its sha256 is stored and checked).
3. ``check_structure``: the segmented shape must have a seat and legs or a back, as every training
   shape has (the two models above still let a long box and a cylinder through: the network
   segments them into one seat and is sure of it).

Fitting (training data only, randomised clouds of a ``structedit synth`` folder's train split,
with other random streams than the segmenter's training, calibration and validation):
``python -m segmentation.recogniser --data /work/data/synth --out segmentation/weights/recogniser.pt``
(``--reuse-network`` keeps the network model of an earlier file and fits the geometry alone).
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
class OneClassModel:
    """A one-class distance to training features. mean, std : (G,); axes : (G, K) principal axes
    of the standardised features; variances : (K,); scale_in, scale_out : the training means of the
    distance in and off those axes; threshold : the largest accepted ``score``."""

    mean: np.ndarray
    std: np.ndarray
    axes: np.ndarray
    variances: np.ndarray
    scale_in: float = 1.0
    scale_out: float = 1.0
    threshold: float = np.inf

    @classmethod
    def fit(cls, features: np.ndarray, std_floor: float = 1e-6) -> "OneClassModel":
        """features: (M, G) of training clouds; ``std_floor`` is added to every feature's spread."""
        from sklearn.decomposition import PCA

        mean, std = features.mean(axis=0), features.std(axis=0) + std_floor
        k = min(COMPONENTS, len(features) - 1, features.shape[1])
        pca = PCA(n_components=k, random_state=0).fit((features - mean) / std)
        model = cls(mean, std, pca.components_.T, np.maximum(pca.explained_variance_, 1e-12))
        inside, outside = model._distances(features)
        model.scale_in, model.scale_out = float(inside.mean()), float(max(outside.mean(), 1e-9))
        model.threshold = float(np.quantile(model.score(features), QUANTILE) * MARGIN)
        return model

    def _distances(self, features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = (np.atleast_2d(features) - self.mean) / self.std  # (B, G)
        coords = z @ self.axes  # (B, K)
        inside = np.sqrt((coords ** 2 / self.variances).sum(axis=1))
        outside = np.linalg.norm(z - coords @ self.axes.T, axis=1)
        return inside, outside

    def score(self, features: np.ndarray) -> np.ndarray:
        """features: (G,) or (B, G) -> (B,) distance to the training clouds (1: their mean)."""
        inside, outside = self._distances(features)
        return (inside / self.scale_in + outside / self.scale_out) / 2

    def to_dict(self) -> tuple[dict, dict]:
        """(tensors, numbers) for a checkpoint."""
        tensors = {k: torch.as_tensor(np.asarray(getattr(self, k), dtype=np.float32))
                   for k in ("mean", "std", "axes", "variances")}
        return tensors, {"scale_in": self.scale_in, "scale_out": self.scale_out, "threshold": self.threshold}

    @classmethod
    def from_dict(cls, tensors: dict, numbers: dict) -> "OneClassModel":
        arrays = {k: tensors[k].double().numpy() for k in ("mean", "std", "axes", "variances")}
        return cls(**arrays, **{k: float(numbers[k]) for k in ("scale_in", "scale_out", "threshold")})


HEIGHT_BINS, RADIUS_BINS, SECTORS = 8, 4, 8


def shape_descriptor(points: np.ndarray) -> np.ndarray:
    """points (N, 3), y up, any yaw -> (HEIGHT_BINS * (RADIUS_BINS + 1) + 3,) features that do not
    change with the yaw: about the centre of the footprint rectangle (``footprint_yaw``), scaled into
    the unit sphere, the log share of points in each (height, radius) cell, the share of the
    ``SECTORS`` directions covered at each height (a chair's back covers one side, a box or a
    cylinder all of them) and the footprint's two sides (sorted) and the height."""
    from .orientation import footprint_yaw, yaw_matrix

    p = np.asarray(points, dtype=np.float64) @ yaw_matrix(footprint_yaw(points)).T
    p = p - (p.min(axis=0) + p.max(axis=0)) / 2
    p /= max(float(np.linalg.norm(p, axis=1).max()), 1e-12)
    y, r, angle = p[:, 1], np.hypot(p[:, 0], p[:, 2]), np.arctan2(p[:, 2], p[:, 0])
    h = np.clip(((y + 1) / 2 * HEIGHT_BINS).astype(int), 0, HEIGHT_BINS - 1)
    cells = np.bincount(h * RADIUS_BINS + np.clip((r * RADIUS_BINS).astype(int), 0, RADIUS_BINS - 1),
                        minlength=HEIGHT_BINS * RADIUS_BINS) / len(p)
    sector = np.clip(((angle + np.pi) / (2 * np.pi) * SECTORS).astype(int), 0, SECTORS - 1)
    outer = r > 0.3
    hits = np.zeros((HEIGHT_BINS, SECTORS))
    np.add.at(hits, (h[outer], sector[outer]), 1)
    coverage = (hits > 0.002 * len(p)).mean(axis=1)  # (HEIGHT_BINS,)
    extent = np.ptp(p, axis=0)
    return np.concatenate([np.log(cells + 1e-3), coverage, np.sort(extent[[0, 2]]), extent[1:2]])


@dataclass
class FurnitureRecogniser:
    """Two one-class models (module docstring): ``network`` on the segmenter's global feature,
    ``geometry`` on ``shape_descriptor``; segmenter_sha256: the checkpoint the features came from."""

    network: OneClassModel
    geometry: OneClassModel
    segmenter_sha256: str = ""

    @classmethod
    def fit(cls, features: np.ndarray, descriptors: np.ndarray, segmenter_sha256: str = "") -> "FurnitureRecogniser":
        """features: (M, G) global features and descriptors: (M, D) of the same training clouds."""
        return cls(OneClassModel.fit(features), OneClassModel.fit(descriptors, std_floor=0.05), segmenter_sha256)

    def scores(self, features: np.ndarray, points: np.ndarray) -> dict[str, float]:
        """features: (G,) of a cloud, points: (N, 3) its upright cloud -> each model's score over its threshold
        (above 1: refused)."""
        return {"network": float(self.network.score(features)[0] / self.network.threshold),
                "geometry": float(self.geometry.score(shape_descriptor(points))[0] / self.geometry.threshold)}

    def recognises(self, features: np.ndarray, points: np.ndarray) -> bool:
        return max(self.scores(features, points).values()) <= 1

    def check(self, features: np.ndarray, points: np.ndarray, where: str = "the cloud") -> None:
        """Raise ``NotFurnitureError`` when either model finds the cloud unlike the training clouds."""
        scores = self.scores(features, points)
        if max(scores.values()) > 1:
            text = ", ".join(f"{k} {v:.2f}" for k, v in scores.items())
            raise NotFurnitureError(f"{where}: not recognised as furniture (a chair, sofa or stool): its distances "
                                    f"to the training clouds over the largest accepted are {text}; "
                                    "--force edits it anyway")

    def save(self, path: str | os.PathLike) -> None:
        from structedit.pretrained import save_checkpoint

        tensors, config = {}, {"segmenter_sha256": self.segmenter_sha256, "quantile": QUANTILE, "margin": MARGIN}
        for name in ("network", "geometry"):
            t, numbers = getattr(self, name).to_dict()
            tensors.update({f"{name}.{k}": v for k, v in t.items()})
            config[name] = numbers
        save_checkpoint(path, {"format_version": 2, "model_class": "FurnitureRecogniser", "config": config,
                               "model": tensors})

    @classmethod
    def from_pretrained(cls, name_or_path: str | os.PathLike | None = None) -> "FurnitureRecogniser":
        """A path or a bundled name under ``segmentation/weights`` (default ``recogniser``)."""
        from structedit.pretrained import load_checkpoint, resolve_checkpoint

        path = resolve_checkpoint(name_or_path or DEFAULT_WEIGHTS, "segmentation", "recogniser")
        data = load_checkpoint(path, "FurnitureRecogniser")
        models = {name: OneClassModel.from_dict({k.split(".", 1)[1]: v for k, v in data["model"].items()
                                                 if k.startswith(name + ".")}, data["config"][name])
                  for name in ("network", "geometry")}
        return cls(**models, segmenter_sha256=str(data["config"].get("segmenter_sha256", "")))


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


def check_structure(shape, where: str = "the cloud") -> None:
    """Raise ``NotFurnitureError`` when the segmented ``Shape`` is a seat alone (or has no seat):
    every chair, sofa and stool the models were trained on has a seat and legs or a back (a sofa is
    a chair without legs, a stool one without a back); a long box or a cylinder comes out as one
    seat, with the two models above sure of it."""
    labels = {p.label for p in shape.leaves()}
    has = lambda name: any(name in label for label in labels)
    if not has("seat") or not (has("leg") or has("back")):
        raise NotFurnitureError(f"{where}: not recognised as furniture: its parts ({', '.join(sorted(labels))}) "
                                "are not a seat with legs or a back; --force edits it anyway")


def check_furniture(points: np.ndarray, where: str = "the cloud") -> None:
    """Raise ``NotFurnitureError`` for a degenerate cloud (``degenerate_reason``)."""
    reason = degenerate_reason(points)
    if reason:
        raise NotFurnitureError(f"{where}: {reason}: not a shape the models can edit; --force edits it anyway")


# ------------------------------------------------------------------------------------ fitting


def training_features(segmenter, data: str, clouds: int, points: int = 4096, seed: int = CLOUD_SEED,
                      progress: bool = True) -> tuple[np.ndarray | None, np.ndarray]:
    """(clouds, G) global features (as ``segment`` computes them, the yaw searched first; None without
    a segmenter) and (clouds, D) ``shape_descriptor``s of randomised clouds of the train split's
    shapes; cloud i uses the random stream ``(seed, i)``."""
    from tqdm import tqdm

    from structedit.datasets import SynthDataset

    from .clouds import CloudConfig, make_cloud
    from .evaluate import pick_entries

    dataset = SynthDataset(data, "train")
    entries = pick_entries(dataset, clouds, seed)
    if not entries:
        raise InputError(f"{data}: the train split is empty")
    rows, descriptors = [], []
    for i, (kind, shape_id) in enumerate(tqdm(entries, desc="features", disable=not progress, mininterval=10)):
        cloud = make_cloud(dataset.load(kind, shape_id), np.random.default_rng([seed, i]), CloudConfig(n_points=points))
        descriptors.append(shape_descriptor(cloud.points))
        if segmenter is not None:
            rows.append(segmenter.features(cloud.points, seed=i))
    return (np.stack(rows) if rows else None), np.stack(descriptors)


def build_parser() -> argparse.ArgumentParser:
    from structedit.cli_util import add_device_option, make_parser

    p = make_parser("python -m segmentation.recogniser", description="Fit the furniture recogniser on training clouds.")
    p.add_argument("--data", required=True, help="a `structedit synth` folder (its train split is used)")
    p.add_argument("--out", required=True, help="the recogniser file to write (.pt)")
    p.add_argument("--segmenter", default=None, help="segmenter weights (default: the bundled ones)")
    p.add_argument("--clouds", type=int, default=900, help="training clouds to fit on")
    p.add_argument("--points", type=int, default=4096, help="points per cloud")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--reuse-network", default=None, metavar="RECOGNISER.pt",
                   help="take the network model from this earlier recogniser fitted by this command with the same "
                        "--data, --clouds, --points and --segmenter, and fit the geometry model alone "
                        "(default: fit both)")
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
    device = resolve_device(args.device)  # a bad --device fails before any file is read
    torch.set_num_threads(args.threads)
    digest = weights_digest(resolve_weights(args.segmenter))
    segmenter = None
    if args.reuse_network is None:
        segmenter = PartSegmenter.from_pretrained(args.segmenter).to(device)
    features, descriptors = training_features(segmenter, args.data, args.clouds, args.points)
    geometry = OneClassModel.fit(descriptors, std_floor=0.05)
    if features is None:
        earlier = FurnitureRecogniser.from_pretrained(args.reuse_network)
        if earlier.segmenter_sha256 != digest:
            raise InputError(f"{args.reuse_network}: fitted to other segmenter weights than {args.segmenter}")
        model = FurnitureRecogniser(earlier.network, geometry, digest)
    else:
        model = FurnitureRecogniser(OneClassModel.fit(features), geometry, digest)
    model.save(args.out)
    for name in ("network", "geometry"):
        part = getattr(model, name)
        if name == "geometry" or features is not None:
            scores = part.score(descriptors if name == "geometry" else features)
            print(f"{name}: training scores median {np.median(scores):.2f}, max {scores.max():.2f}; "
                  f"threshold {part.threshold:.2f}")
    print(f"fitted on {len(descriptors)} training clouds; wrote {args.out}")
    return 0


if __name__ == "__main__":
    import sys

    from structedit.cli_util import run_cli

    sys.exit(run_cli("segmentation.recogniser", main))
