"""Refusing what is not furniture: degenerate clouds, clouds unlike every training cloud, and
clouds whose parts are not a seat carried by legs or under a back.

Three checks, all before any edit (``--force`` skips them):

1. ``degenerate_reason(points)``: too few distinct points (fewer than ``MIN_DISTINCT``), all points
   in one spot, on a line or in a plane (the principal extents: the second or third below
   ``FLAT_RATIO`` of the first), or points that fill a volume instead of lying on surfaces
   (``local_dimension`` above ``MAX_DIMENSION``: a scan or a sampled mesh is a surface, dimension 2,
   raised toward 3 by noise, edges and the two faces of thin parts; uniform noise or a blob is 3).
   Pure geometry, no model.
2. ``FurnitureRecogniser``: a one-class model fitted on furniture alone (so nothing is tuned to the
   kinds of non-furniture it is shown) on the segmenter's global feature of the cloud (the
   max-pooled 512-d feature of its first pass after the yaw search, ``SegmentationResult.features``):
   ``OneClassModel``, the features standardised, projected on their ``COMPONENTS`` principal
   axes, the Mahalanobis distance there (whitened PCA) plus the standardised residual off those
   axes, each divided by its mean on the training clouds; a cloud is refused when the score is
   above the ``QUANTILE`` of the training clouds' scores times ``MARGIN``. It belongs to one
   segmenter checkpoint (its sha256 is stored and checked).
3. ``check_structure``: the segmented shape must have a seat and legs or a back, as every training
   shape has (a sofa is a chair without legs, a stool one without a back), and the seat must be a
   slab: its points span at most ``SEAT_SPAN`` of the shape's height, legs under it or a back above
   it taking the rest. A box, a cylinder, a car body or a cone comes out of the segmenter as one
   tall "seat" (with the network sure of it: they are made of the same flat and round pieces as
   the training shapes). A table needs a top on a base the same way; a cabinet two kinds of part
   and a rectangular footprint: at most ``MAX_EMPTY_CORNERS`` of its four corners empty
   (``empty_corners``). A mug and a bottle segment as cabinets of curved panels, with the network's
   features within the furniture recogniser's reach; round, they leave three or four corners
   empty, where held-out cabinets leave none and scans cut on one side at most two
   (``RESULTS.md``). The limits are set a priori: a corner square of 0.12 of each side lies outside
   the circle in the square, which misses the square's corners up to 0.146.

Until 2026-12-18 a second one-class model on a hand-made descriptor of where the points lie about
the up axis (cells of height and radius) stood beside the network's; it refused tall swivel chairs
(a centre column and five feet, proportions beyond the synthetic set's), put the real PartNet chair
at 0.95 of its threshold, and let a cube, a car and uniform noise through (``benchmarks/refusal.py``):
the seat-span rule and the local dimension now do its work, each with a reason a user can read.
Their limits are set a priori, not fitted: ``MAX_DIMENSION`` three quarters of the way from a
surface to a volume, ``SEAT_SPAN`` so that legs or a back take at least a third of the height. On
the benchmark's furniture the largest local dimension is 2.68 (copies with twice the training's
noise) and the largest seat span 0.62; its non-furniture have 2.89 and more (noise) and 0.79 and
more (tall seats). Scans with a quarter of the cloud cut off one side were refused 6 times in 80 by
the network model while its fitting clouds missed at most 8% per missing region; since 2026-12-22 a
quarter of them (``SIDE_CUT_SHARE``) lose up to ``SIDE_CUT_MAX`` of their points on one side
(``clouds.side_cut``), and 2 of the 80 are refused, 1 by the network model (``RESULTS.md``).

Fitting (training data only, randomised clouds of a ``structedit synth`` folder's train split,
with other random streams than the segmenter's training, calibration and validation):
``python -m segmentation.recogniser --data /work/data/synth --out segmentation/weights/recogniser.pt``.
The file is a plain dict of tensors and numbers (``torch.load(weights_only=True)``).
"""
from __future__ import annotations

import argparse
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import torch

from structedit.errors import InputError

MIN_DISTINCT = 32  # fewer distinct points than this are not a shape
DISTINCT_STEP = 2.0 ** -20  # points nearer than this share of the largest extent are one point
FLAT_RATIO = 0.01  # a principal extent below this share of the largest: a line or a plane
MAX_DIMENSION = 2.75  # a local dimension above this (3/4 of the way from a surface, 2, to a volume, 3) fills a volume
DIMENSION_POINTS = 4096  # the local dimension is measured among at most this many of the cloud's points ...
DIMENSION_NEIGHBOURS = 32  # ... at the scale of this many nearest neighbours ...
DIMENSION_QUERIES = 256  # ... of this many of them
SEAT_SPAN = 2 / 3  # the seat's points span at most this share of the shape's height ...
SPAN_QUANTILE = 0.05  # ... each span from this quantile of the points' heights to 1 minus it
COMPONENTS = 32  # principal axes of the training features kept
QUANTILE = 0.99  # of the training clouds' scores ...
MARGIN = 1.5  # ... times this is the largest score accepted
DEFAULT_WEIGHTS = "recogniser"
SIDE_CUT_SHARE = 0.25  # of the fitting clouds lose a side ...
SIDE_CUT_MAX = 0.3  # ... at most this share of their points (U(0, this))
CLOUD_SEED = 31337  # random streams of the fitting clouds (not the segmenter's training, calibration or validation)


class NotFurnitureError(InputError):
    """A cloud the models do not recognise as furniture (``--force`` edits it anyway)."""


def degenerate_reason(points: np.ndarray) -> str | None:
    """points (N, 3) -> why they cannot be a piece of furniture, or None."""
    points = np.asarray(points, dtype=np.float64)
    if len(points) == 0 or np.ptp(points, axis=0).max() == 0:
        return "all points lie in one spot (zero extent)"
    distinct = distinct_points(points)
    if len(distinct) < MIN_DISTINCT:
        return f"only {len(distinct)} distinct points (at least {MIN_DISTINCT} are needed)"
    spread = np.sqrt(np.maximum(np.linalg.eigvalsh(np.cov(points.T))[::-1], 0))  # (3,) largest first
    if spread[1] < FLAT_RATIO * spread[0]:
        return "the points lie on a line"
    if spread[2] < FLAT_RATIO * spread[0]:
        return "the points lie in a plane"
    dimension = local_dimension(distinct)
    if dimension > MAX_DIMENSION:
        return (f"the points fill a volume instead of lying on surfaces (local dimension {dimension:.2f}: "
                f"a surface has 2, a volume 3; at most {MAX_DIMENSION} is accepted)")
    return None


def distinct_points(points: np.ndarray) -> np.ndarray:
    """points (N, 3), not all in one spot -> (M, 3) the distinct ones, moved and scaled to a largest
    extent of 1 and rounded to ``DISTINCT_STEP`` of it (so each row packs into one int64 key)."""
    points = np.asarray(points, dtype=np.float64)
    grid = np.round((points - points.min(axis=0)) / np.ptp(points, axis=0).max() / DISTINCT_STEP).astype(np.int64)
    _, first = np.unique((grid[:, 0] << 42) | (grid[:, 1] << 21) | grid[:, 2], return_index=True)  # 21 bits each
    return grid[first] * DISTINCT_STEP


def local_dimension(points: np.ndarray, seed: int = 0) -> float:
    """points (M, 3), distinct -> the cloud's intrinsic dimension at the scale of ``DIMENSION_NEIGHBOURS``
    nearest neighbours among a seeded subset of ``DIMENSION_POINTS`` points (so the scale is a share of
    the shape, not of the scanner's density): Levina and Bickel's maximum-likelihood estimate at
    ``DIMENSION_QUERIES`` seeded points, pooled as MacKay and Ghahramani do (the mean of the inverse
    estimates, inverted). About 1 on a line, 2 on surfaces, 3 filling a volume."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(seed)
    if len(points) > DIMENSION_POINTS:
        points = points[rng.choice(len(points), DIMENSION_POINTS, replace=False)]
    k = min(DIMENSION_NEIGHBOURS, len(points) - 1)
    queries = points[rng.choice(len(points), min(DIMENSION_QUERIES, len(points)), replace=False)]
    distance = cKDTree(points).query(queries, k + 1)[0][:, 1:]  # (Q, k) ascending, the query itself dropped
    inverse = np.log(distance[:, -1:] / distance[:, :-1]).mean(axis=1)  # (Q,) 1 / (each point's estimate)
    return float(1 / max(inverse.mean(), 1e-12))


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


@dataclass
class FurnitureRecogniser:
    """The one-class model of the segmenter's global feature (module docstring);
    segmenter_sha256: the checkpoint the features came from."""

    network: OneClassModel
    segmenter_sha256: str = ""

    @classmethod
    def fit(cls, features: np.ndarray, segmenter_sha256: str = "") -> "FurnitureRecogniser":
        """features: (M, G) global features of training clouds."""
        return cls(OneClassModel.fit(features), segmenter_sha256)

    def scores(self, features: np.ndarray) -> dict[str, float]:
        """features: (G,) of a cloud -> the model's score over its threshold (above 1: refused)."""
        return {"network": float(self.network.score(features)[0] / self.network.threshold)}

    def recognises(self, features: np.ndarray) -> bool:
        return max(self.scores(features).values()) <= 1

    def check(self, features: np.ndarray, where: str = "the cloud") -> None:
        """Raise ``NotFurnitureError`` when the model finds the cloud unlike the training clouds."""
        scores = self.scores(features)
        if max(scores.values()) > 1:
            text = ", ".join(f"{k} {v:.2f}" for k, v in scores.items())
            raise NotFurnitureError(f"{where}: not recognised as furniture (a chair, sofa, stool, table or cabinet): "
                                    f"its distance to the training clouds over the largest accepted is {text}; "
                                    "--force (force=True) goes on anyway")

    def save(self, path: str | os.PathLike, provenance: dict | None = None) -> None:
        """Write the model (``provenance``: the record ``structedit info`` prints)."""
        from structedit.pretrained import save_checkpoint

        tensors, numbers = self.network.to_dict()
        config = {"segmenter_sha256": self.segmenter_sha256, "quantile": QUANTILE, "margin": MARGIN, "network": numbers}
        save_checkpoint(path, {"format_version": 3, "model_class": "FurnitureRecogniser", "config": config,
                               "model": {f"network.{k}": v for k, v in tensors.items()},
                               **({"provenance": provenance} if provenance else {})})

    @classmethod
    def from_pretrained(cls, name_or_path: str | os.PathLike | None = None) -> "FurnitureRecogniser":
        """A path or a bundled name under ``segmentation/weights`` (default ``recogniser``)."""
        from structedit.pretrained import load_checkpoint, resolve_checkpoint

        path = resolve_checkpoint(name_or_path or DEFAULT_WEIGHTS, "segmentation", "recogniser")
        data = load_checkpoint(path, "FurnitureRecogniser")
        network = OneClassModel.from_dict({k.split(".", 1)[1]: v for k, v in data["model"].items()
                                           if k.startswith("network.")}, data["config"]["network"])
        return cls(network, segmenter_sha256=str(data["config"].get("segmenter_sha256", "")))


def fitted_model(segmenter_weights: str | os.PathLike | None, pattern: str, load: Callable):
    """The model fitted to these segmenter weights (a name or path; None: the bundled chair segmenter):
    of the ``pattern`` files under ``segmentation/weights`` and in the weights' own folder (where a
    fitting command's ``--out`` put one for a segmenter you trained), read by ``load``, the first that
    stored their sha256; None if none did. A file there that ``load`` cannot read is passed over with
    a warning (another file of that name, not a fitted model)."""
    import warnings
    from importlib import resources

    from .segmenter import resolve_weights

    weights = Path(resolve_weights(segmenter_weights)).resolve()
    digest = weights_digest(weights)
    folders = dict.fromkeys([Path(str(resources.files("segmentation") / "weights")).resolve(), weights.parent])
    for path in (p for folder in folders for p in sorted(folder.glob(pattern))):
        try:
            model = load(path)
        except (InputError, OSError) as e:
            warnings.warn(f"{path} passed over: {str(e).splitlines()[0] if str(e) else type(e).__name__}", stacklevel=2)
            continue
        if model.segmenter_sha256 == digest:
            return model
    return None


def recogniser_for(segmenter_weights: str | os.PathLike | None) -> FurnitureRecogniser | None:
    """The recogniser fitted to these segmenter weights (``fitted_model``, bundled or beside them);
    otherwise a warning and None (then only degenerate clouds are refused)."""
    import warnings

    model = fitted_model(segmenter_weights, "*recogniser*.pt", FurnitureRecogniser.from_pretrained)
    if model is None:
        warnings.warn("no recogniser was fitted to these segmenter weights (none bundled, none beside them): "
                      "clouds are only checked for degenerate shapes", stacklevel=2)
    return model


CORNER_SIZE = 0.12  # a corner of a footprint rectangle: this share of each of its sides ...
CORNER_FLOOR = 0.001  # ... is empty with fewer than this share of the points (outliers aside)
MAX_EMPTY_CORNERS = 2  # a cabinet leaves at most this many of its four footprint corners empty
FOOTPRINT_QUANTILE = 0.01  # the footprint rectangle spans this to 1 minus this quantile along each side

TALLEST_TABLE = 2.2  # a table stands at most this many times as tall as its footprint's longer side (real
# PartNet tables of the ShapeAssembly import: 99.9% below 2.1, 3 of 5,032 above 2.2; benchmarks/table_height.py)

SLABS = {"chair": ("seat", ("leg", "back"), "a seat with legs or a back", "legs under it or a back above it"),
         "table": ("tabletop", ("leg", "support", "pedestal", "panel", "foot", "base", "runner", "caster"),
                   "a top with a base", "a base under it")}  # root label -> what a shape of it must hold


def check_structure(shape, points: np.ndarray, point_part: np.ndarray, where: str = "the cloud") -> None:
    """Raise ``NotFurnitureError`` unless the segmented ``Shape`` has the slab of its category (``SLABS``:
    a chair's seat, a table's top) and a part that carries it (legs, a back, a base): every chair, sofa,
    stool and table the models were trained on has (a sofa is a chair without legs, a stool one without
    a back), and the slab's points span at most ``SEAT_SPAN`` of the height of the cloud (points (N, 3), y
    up, in the shape's frame; point_part (N,): each point's pre-order node of ``shape``; ``seat_span``).
    A box, a cylinder or a car segments as one tall seat. A cabinet (or any other category) needs two
    distinct leaf labels: a closed box is close to a cabinet, which the recogniser is left to tell; a
    cabinet's footprint at most ``MAX_EMPTY_CORNERS`` empty corners (``empty_corners``: a bottle or a
    mug segments as a cabinet of curved panels)."""
    labels = {p.label for p in shape.leaves()}
    category = shape.root.label
    if category not in SLABS:
        if len(labels) < 2:
            raise NotFurnitureError(f"{where}: not recognised as furniture: it segments as one kind of part "
                                    f"({', '.join(labels)}) of a {category.replace('_', ' ')}; --force (force=True) goes on anyway")
        if category == "storage_furniture" and (empty := empty_corners(points)) > MAX_EMPTY_CORNERS:
            raise NotFurnitureError(f"{where}: not recognised as furniture: {empty} of the 4 corners of its footprint "
                                    f"are empty (a cabinet's panels reach every corner; a scan may miss "
                                    f"{MAX_EMPTY_CORNERS}); --force (force=True) goes on anyway")
        return
    slab, _, whole, rest = SLABS[category]
    if not holds_slab(shape):
        raise NotFurnitureError(f"{where}: not recognised as furniture: its parts ({', '.join(sorted(labels))}) "
                                f"are not {whole}; --force (force=True) goes on anyway")
    share = seat_span(shape, points, point_part)
    if share > SEAT_SPAN:
        raise NotFurnitureError(f"{where}: not recognised as furniture: its {slab} spans {100 * share:.0f}% of its "
                                f"height (at most {100 * SEAT_SPAN:.0f}%: a {slab} is a slab with {rest}); "
                                "--force (force=True) goes on anyway")


def holds_slab(shape, ignore: frozenset = frozenset()) -> bool:
    """Whether a ``Shape`` of a ``SLABS`` category has its slab (a leaf under a node named like it)
    and a leaf that carries it (a label naming one of the carriers); childless nodes at the label
    paths ``ignore`` do not count (an edit's emptied nodes: a table base whose legs it deleted)."""
    slab, carriers, _, _ = SLABS[shape.root.label]
    leaves = [(path, p.label) for path, p in shape.walk() if p.is_leaf and path not in ignore]
    return (any(slab in path for path, _ in leaves)
            and any(c in label for c in carriers for _, label in leaves))


def seat_span(shape, points: np.ndarray, point_part: np.ndarray) -> float:
    """The height the points of the slab leaves (``SLABS``: a chair's seat, a table's top) span over the
    height all points span (``check_structure``'s arguments), each from the ``SPAN_QUANTILE`` to the
    1 - ``SPAN_QUANTILE`` quantile of the heights, so that stray points and the few points of a
    neighbouring part that the segmenter gives the seat (a sofa's armrests) do not count; 0 without
    slab points."""
    slab = SLABS.get(shape.root.label, SLABS["chair"])[0]
    is_seat = np.array([p.is_leaf and slab in path for path, p in shape.walk()])[np.asarray(point_part)]  # (N,)
    height = np.asarray(points, dtype=np.float64)[:, 1]
    span = lambda y: float(np.diff(np.quantile(y, [SPAN_QUANTILE, 1 - SPAN_QUANTILE]))[0]) if len(y) else 0.0
    return span(height[is_seat]) / max(span(height), 1e-12)


def footprint_frame(points: np.ndarray) -> np.ndarray:
    """An upright cloud (N, 3), y up, turned about y so that its footprint rectangle's sides
    (``orientation.footprint_yaw``) lie along x and z -> (N, 3) float64."""
    from .orientation import footprint_yaw, yaw_matrix

    points = np.asarray(points, dtype=np.float64)
    return points @ yaw_matrix(footprint_yaw(points)).T


def height_over_width(points: np.ndarray) -> float:
    """An upright cloud's (N, 3), y up, height over the longer side of its footprint rectangle, each
    from the ``FOOTPRINT_QUANTILE`` to the 1 minus it quantile (a floor lamp about 2.4, a table at most
    ``TALLEST_TABLE``)."""
    lo, hi = np.quantile(footprint_frame(points), [FOOTPRINT_QUANTILE, 1 - FOOTPRINT_QUANTILE], axis=0)
    extent = hi - lo  # (3,)
    return float(extent[1] / max(extent[0], extent[2], 1e-12))


def empty_corners(points: np.ndarray) -> int:
    """How many of the 4 corners of an upright cloud's footprint rectangle (points (N, 3), y up; the
    x-z rectangle of ``orientation.footprint_yaw``, from the ``FOOTPRINT_QUANTILE`` to the 1 minus it
    quantile along each side) hold fewer than ``CORNER_FLOOR`` of the points in the square of
    ``CORNER_SIZE`` of each side at the corner. A box, a cabinet or a bookcase has none; a cylinder,
    a bottle or a mug (round, a handle on one side) 3 or 4: the circle in a square misses the square's
    corners up to 0.146 of its side."""
    flat = footprint_frame(points)[:, [0, 2]]  # (N, 2) along the rectangle's sides
    lo, hi = np.quantile(flat, [FOOTPRINT_QUANTILE, 1 - FOOTPRINT_QUANTILE], axis=0)
    u = (flat - lo) / np.maximum(hi - lo, 1e-12)  # (N, 2), the rectangle in [0, 1]^2
    near = np.stack([u < CORNER_SIZE, u > 1 - CORNER_SIZE])  # (2, N, 2): near the low / high side, per axis
    shares = [(near[a, :, 0] & near[b, :, 1]).mean() for a in (0, 1) for b in (0, 1)]
    return sum(share < CORNER_FLOOR for share in shares)


def check_furniture(points: np.ndarray, where: str = "the cloud") -> None:
    """Raise ``NotFurnitureError`` for a degenerate cloud (``degenerate_reason``)."""
    reason = degenerate_reason(points)
    if reason:
        raise NotFurnitureError(f"{where}: {reason}: not a shape the models can edit; --force (force=True) goes on anyway")


# ------------------------------------------------------------------------------------ fitting


def training_features(segmenter, data: str, clouds: int, points: int = 4096, seed: int = CLOUD_SEED,
                      progress: bool = True) -> np.ndarray:
    """(clouds, G) global features (as ``segment`` computes them, the yaw searched first) of randomised
    clouds of the train split's shapes; cloud i uses the random stream ``(seed, i)``, and ``(seed, i,
    1)`` for its side cut: ``SIDE_CUT_SHARE`` of the clouds lose up to ``SIDE_CUT_MAX`` of their points
    on one side (``clouds.side_cut``), as a scan that missed it."""
    from tqdm import tqdm

    from .clouds import CloudConfig, make_cloud, side_cut
    from .evaluate import pick_entries
    from .label_space import load_split

    dataset = load_split(data, "train")
    entries = pick_entries(dataset, clouds, seed)
    rows = []
    for i, (kind, shape_id) in enumerate(tqdm(entries, desc="features", disable=not progress, mininterval=10)):
        cloud = make_cloud(dataset.load(kind, shape_id), np.random.default_rng([seed, i]), CloudConfig(n_points=points))
        cut = np.random.default_rng([seed, i, 1])
        kept = side_cut(cloud.points, cut.uniform(0, SIDE_CUT_MAX), cut) if cut.random() < SIDE_CUT_SHARE else slice(None)
        rows.append(segmenter.features(cloud.points[kept], seed=i))
    return np.stack(rows)


def build_parser() -> argparse.ArgumentParser:
    from structedit.cli_util import add_device_option, int_in, make_parser

    p = make_parser("python -m segmentation.recogniser", description="Fit the furniture recogniser on training clouds.")
    p.add_argument("--data", required=True,
                   help="the segmenter's training data: a `structedit synth` or StructureNet folder (train split)")
    p.add_argument("--out", required=True, help="the recogniser file to write (.pt)")
    p.add_argument("--segmenter", default=None, help="segmenter weights (default: the bundled ones)")
    p.add_argument("--clouds", type=int, default=900, help="training clouds to fit on")
    p.add_argument("--points", type=int_in(256, 1 << 17), default=4096, help="points per cloud")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    add_device_option(p)
    return p


def weights_digest(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a weights file (to tell which segmenter a recogniser belongs to)."""
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def main(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(list(argv))
    from structedit.cli_util import check_outside, check_spares_inputs, check_weights_output, resolve_device

    from .segmenter import PartSegmenter, resolve_weights

    check_outside(args.data, out=args.out)
    weights = resolve_weights(args.segmenter)
    check_spares_inputs([weights], out=args.out)
    check_weights_output(out=args.out)
    if args.clouds < COMPONENTS + 2:
        raise InputError(f"--clouds must be at least {COMPONENTS + 2}")
    device = resolve_device(args.device)  # a bad --device fails before any file is read
    torch.set_num_threads(args.threads)
    digest = weights_digest(weights)
    segmenter = PartSegmenter.from_pretrained(args.segmenter).to(device)
    features = training_features(segmenter, args.data, args.clouds, args.points)
    if len(features) < COMPONENTS + 2:
        raise InputError(f"{args.data}: its train split gives {len(features)} clouds; the one-class model needs "
                         f"at least {COMPONENTS + 2}")
    model = FurnitureRecogniser.fit(features, digest)
    from structedit.provenance import command_line, invocation, parent_record, run_record

    model.save(args.out, run_record(data=args.data, split="train", seed=CLOUD_SEED, steps=0,
                                    schedule="none: a one-class model (whitened PCA) of the segmenter's features",
                                    invocations=[invocation(command_line("python -m segmentation.recogniser", argv), 0)],
                                    parent=parent_record(Path(weights).resolve()), clouds=args.clouds,
                                    points=args.points))
    scores = model.network.score(features)
    print(f"network: training scores median {np.median(scores):.2f}, max {scores.max():.2f}; "
          f"threshold {model.network.threshold:.2f}")
    print(f"fitted on {len(features)} training clouds; wrote {args.out}")
    return 0


if __name__ == "__main__":
    import sys

    from structedit.cli_util import run_cli

    sys.exit(run_cli("segmentation.recogniser", main))
