"""Which axis of a cloud is up (``--up auto``): a linear model on how the points lie along each
candidate axis and on what the furniture segmenter makes of the cloud stood up that way, and a prior
on the axes files come with.

A file's up axis is a convention: y in ShapeNet, PartNet and most scanning apps, z in ModelNet and
CAD tools, anything in a mesh exported by hand. ``find_up`` tries the six axes of ``UP_AXES``: each
candidate stands the cloud up as ``--up`` with that axis would (``up_matrix``) and gets
``candidate_features`` (F,): ``height_features`` (the geometry: histograms of the height, coarse
and near the top and the bottom; how the top and bottom slabs and eight height bands cover the
footprint, in the frame of its smallest rectangle, ``footprint_yaw``, so no yaw is assumed; the
extents) and the segmenter's view of its best turn about the new up axis (the max and mean of
``PartSegmenter.search_yaw``'s scores: a chair on its side is no chair the network knows; the
probability on each category's classes and on no part). ``UprightModel`` holds a weight vector w
(F,) of a logistic regression without intercept on the standardised feature difference of the true
up axis and each wrong one (``fit_upright``, on train-split clouds stood on a random axis of the
six), and a log prior over the six (``convention_prior``: by default 2/3 of files y or z up, 1/12
each other axis): the candidate with the largest ``w . f`` + log prior is up. Its ``scores`` are the
softmax of that over the six, recorded in the summary JSON.

Upright and upside down are told apart by where the mass and the slabs lie (a top over legs, a seat
over a base); a cabinet is nearly a closed box either way, and is the category the features miss
most: the prior is what finds a y- or z-up cabinet file, and a cabinet stood on another axis is
often read upside down (``benchmarks/up_axis.py``, per category and data source, both ways). A
floor under the shape (``segmentation.floor``: a scan's patch of the floor it stands on) is left out
of the candidate it lies under and of the opposite one, over which it lies, before they are judged, so
that either way up a scan reads as the clean shape the model was fitted on (floored clouds on a random
axis 0.60 -> 0.78 found, ``benchmarks/up_axis.py --floor``; 0.75 leaving out the floor under a candidate
only, whose opposite then carried it on top like a tabletop). A clean table stood upside down shows its
top as a floor, so both its ways up are judged without the top (clean clouds 0.83 either way). The
floor also decides between the conventions (``CONVENTIONS``): when the cloud stood up on y or on z has
a floor under it, that axis is up. Only those two: stood
upside down, a clean table's top looks like a floor (rebuilt table meshes as y- and z-up files: 0.70
found with a floor on any axis deciding, 1.00 without; ``benchmarks/up_axis.py``). A cloud larger
than ``FIND_POINTS`` is judged on a seeded subset of that many points. A named axis (``--up y``, the
default) is checked the same way by the CLIs: ``up_doubt`` words a warning when the model puts at most
``DOUBT_SCORE`` on it (the rule and its threshold chosen on train-split clouds, ``benchmarks/up_doubt.py``;
held out, ``benchmarks/up_axis.py``: see RESULTS.md). The model uses the segmenter's outputs, so it
belongs to one segmenter checkpoint (its sha256 is stored and checked, as the recogniser's).

``python -m segmentation.upright --data DIR [DIR ...] --out OUT [--segmenter furniture_segmenter]
[--clouds 300] [--convention-share 0.667]`` fits it on the TRAIN splits of StructureNet folders. The
file is a plain dict of tensors and numbers (``torch.load(weights_only=True)``).
"""
from __future__ import annotations

import argparse
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from structedit.errors import InputError

from .floor import MIN_POINTS, floor_mask
from .orientation import UP_AXES, footprint_yaw, opposite_axis, up_matrix, yaw_matrix
from .pairwise_fit import FOLDS, fit_pairwise
from .subset import distinct_subset

AUTO_UP = "auto"  # the CLIs' and ``EditPipeline``'s name for "find the up axis"
UP_POINTS = 4096  # points the geometry is measured on (a seeded subsample of a larger cloud)
CONVENTIONS = ("y", "z")  # the up axes files come with (PartNet/ShapeNet, ModelNet/CAD): a floor decides between them
FIND_POINTS = 20_000  # points the up axis is found on (a seeded subset of a larger cloud: a scan's million)
HEIGHT_BANDS = 8
DEFAULT_WEIGHTS = "upright"
CONVENTION_SHARE = 2 / 3  # prior share of y- or z-up files: half the files in a convention, half on any of the six axes
UP_SEED = 4242  # random streams of the fitting clouds (the segmenter's training shapes, other clouds of them)
DOUBT_SCORE = 0.03  # a named up axis is doubted when the upright model puts at most this on it (``up_doubt``; chosen
# on train-split clouds, benchmarks/up_doubt.py: no y-up file warned, 97% of z-up ones)


def height_features(points: np.ndarray, seed: int = 0) -> np.ndarray:
    """points: (N, 3) a cloud stood up on a candidate axis (y up) -> (F_geo,) shares of points, of grid
    cells and of extents: independent of scale, position and the turn about y."""
    if len(points) > UP_POINTS:
        points = points[np.random.default_rng(seed).choice(len(points), UP_POINTS, replace=False)]
    points = points @ yaw_matrix(footprint_yaw(points)).T
    low, high = points.min(axis=0), points.max(axis=0)
    extent = np.maximum(high - low, 1e-9)
    x, y, z = ((points - low) / extent).T
    n = len(points)
    parts = [np.histogram(y, 20, (0, 1))[0] / n,
             np.histogram(y, 10, (0.85, 1))[0] / n, np.histogram(y, 10, (0, 0.15))[0] / n,
             [extent[1] / extent.max(), min(extent[0], extent[2]) / max(extent[0], extent[2])]]
    for slab in (y > 0.9, y > 0.97, y < 0.1, y < 0.03):  # the top and bottom slabs: how much of the footprint
        cells = np.histogram2d(x[slab], z[slab], 8, [[0, 1], [0, 1]])[0]
        parts.append([(cells > 0).mean(), slab.mean()])
    for band in range(HEIGHT_BANDS):  # each band of the height: its cover of the footprint, spread and widths
        inside = (y >= band / HEIGHT_BANDS) & (y < (band + 1) / HEIGHT_BANDS)
        if not inside.any():
            parts.append([0.0, 0.0, 0.0, 0.0])
            continue
        cells = np.histogram2d(x[inside], z[inside], 8, [[0, 1], [0, 1]])[0]
        widths = sorted((np.ptp(x[inside]), np.ptp(z[inside])))  # the footprint's two sides, either way round
        parts.append([(cells > 0).mean(), np.hypot(x[inside] - 0.5, z[inside] - 0.5).mean(), *widths])
    return np.concatenate([np.asarray(p, dtype=np.float64) for p in parts])


def candidate_features(points: np.ndarray, segmenter, seed: int = 0,
                       floors: dict[str, np.ndarray] | None = None) -> np.ndarray:
    """points: (N, 3) a cloud in its file's frame -> (len(UP_AXES), F) ``height_features`` and what the
    segmenter makes of the cloud stood up on each axis, without the floor found under it or over it (the
    opposite axis's; ``floors``, None: ``floor_masks``): its certainty (max and mean of the yaw search's
    scores), the probability it puts on each category's classes and on no part, over the best turn."""
    from .clouds import normalize_points

    points = np.asarray(points, dtype=np.float64)
    floors = floor_masks(points) if floors is None else floors
    rows = []
    for axis in UP_AXES:
        kept = ~(floors[axis] | floors[opposite_axis(axis)])  # the opposite's floor lies over it
        if kept.sum() < MIN_POINTS:  # two slabs and little between: nothing left to judge without them
            kept[:] = True
        upright = normalize_points((points @ up_matrix(axis).T)[kept])[0].astype(np.float64)
        _, scores, sems = segmenter.search_yaw(upright, seed)  # sems: (n, C+1), class 0 no part
        rows.append(np.concatenate([height_features(upright, seed), [np.nanmax(scores), np.nanmean(scores)],
                                    segmenter.label_space.category_mass(sems[:, 1:]), [sems[:, 0].mean()]]))
    return np.stack(rows)


def convention_prior(share: float) -> np.ndarray:
    """(len(UP_AXES),) log prior of a file's up axis: ``share`` of files y or z up (half each, the
    conventions of PartNet/ShapeNet and of ModelNet/CAD), the rest spread over the other four axes;
    1/3 is no preference."""
    if not 0 < share < 1:
        raise InputError(f"the share of y- or z-up files must lie between 0 and 1, not {share}")
    return np.log([share / 2 if axis in CONVENTIONS else (1 - share) / 4 for axis in UP_AXES])


@dataclass
class UprightModel:
    """weights: (F,) on standardised ``candidate_features``; scale: (F,) their standard deviations
    on the fitting clouds; log_prior: (len(UP_AXES),) of the file's axis (``convention_prior``; zeros:
    none); segmenter_sha256: the checkpoint whose certainty the features hold."""

    weights: np.ndarray
    scale: np.ndarray
    segmenter_sha256: str = ""
    log_prior: np.ndarray = field(default_factory=lambda: np.zeros(len(UP_AXES)))

    def scores(self, features: np.ndarray) -> np.ndarray:
        """features: (len(UP_AXES), F) -> (len(UP_AXES),) the posterior of each candidate: the softmax
        of ``w . f`` plus the log prior."""
        logits = (np.asarray(features) / self.scale) @ self.weights + self.log_prior
        e = np.exp(logits - logits.max())
        return e / e.sum()

    def save(self, path: str | os.PathLike, provenance: dict | None = None) -> None:
        """Write the model atomically (``provenance``: ``structedit.provenance.run_record``)."""
        import torch

        from structedit.pretrained import save_checkpoint

        config = {"segmenter_sha256": self.segmenter_sha256, "axes": list(UP_AXES)}
        save_checkpoint(path, {"format_version": 3, "model_class": "UprightModel", "config": config,
                               "model": {k: torch.as_tensor(v, dtype=torch.float64) for k, v in
                                         (("weights", self.weights), ("scale", self.scale),
                                          ("log_prior", self.log_prior))},
                               **({"provenance": provenance} if provenance else {})})

    @classmethod
    def from_pretrained(cls, name_or_path: str | os.PathLike | None = None) -> "UprightModel":
        """A path or a bundled name under ``segmentation/weights`` (default ``upright``)."""
        from structedit.pretrained import load_checkpoint, resolve_checkpoint

        data = load_checkpoint(resolve_checkpoint(name_or_path or DEFAULT_WEIGHTS, "segmentation", "upright model"),
                               "UprightModel")
        model = data["model"]
        return cls(model["weights"].numpy(), model["scale"].numpy(), str(data["config"].get("segmenter_sha256", "")),
                   model["log_prior"].numpy())


def upright_model_for(segmenter_weights: str | os.PathLike | None) -> UprightModel | None:
    """The ``*upright*.pt`` model fitted to these segmenter weights (``recogniser.fitted_model``:
    bundled, or beside them), or None."""
    from .recogniser import fitted_model

    return fitted_model(segmenter_weights, "*upright*.pt", UprightModel.from_pretrained)


def find_up(points: np.ndarray, segmenter, model: UprightModel | None, seed: int = 0) -> tuple[str, dict[str, float]]:
    """points: (N, 3) in the file's frame (a seeded subset of ``FIND_POINTS`` of a larger cloud is
    judged) -> (the up axis of ``UP_AXES``: the best scored, or the best scored of the ``CONVENTIONS``
    with a floor under the cloud, ``floor_masks``; {axis: the model's score}); InputError when the
    segmenter or the model is None."""
    if segmenter is None or model is None:
        raise InputError("finding the up axis needs the furniture segmenter and the upright model fitted to it "
                         "(segmentation/weights/upright.pt); name the axis instead (--up y, --up z, ...)")
    points = np.asarray(points, dtype=np.float64)
    points = points[distinct_subset(points, FIND_POINTS, seed)]  # the file's point order changes nothing
    floors = floor_masks(points)
    scores = model.scores(candidate_features(points, segmenter, seed, floors))
    floored = np.array([floors[axis].any() for axis in UP_AXES]) & np.isin(UP_AXES, CONVENTIONS)
    best = np.where(floored, scores, -np.inf).argmax() if floored.any() else scores.argmax()
    return UP_AXES[int(best)], {a: float(s) for a, s in zip(UP_AXES, scores)}


def up_doubt(named: str, found: str, scores: dict[str, float]) -> str | None:
    """Why the up axis ``named`` (``--up``, the default y included) looks wrong, or None: ``find_up``
    answered ``found``, another axis, and put at most ``DOUBT_SCORE`` on ``named`` (``scores``: its
    {axis: score}). A z-up file read with y up lies on its back and is edited as something else (a
    chair as a table)."""
    if found == named or scores.get(named, 0.0) > DOUBT_SCORE:
        return None
    return (f"read with {named} up, the cloud looks {found}-up (the upright model's score {scores[found]:.2f}, "
            f"{scores.get(named, 0.0):.2f} for {named}): if its file is {found}-up, --up {found} reads it so "
            "(--up auto finds the axis)")


def floor_masks(points: np.ndarray) -> dict[str, np.ndarray]:
    """points: (N, 3) in the file's frame -> {axis of ``UP_AXES``: (N,) bool, the floor under the cloud
    stood up on that axis (``floor_mask``; all False: none)}."""
    return {axis: floor_mask(points @ up_matrix(axis).T) for axis in UP_AXES}


# ------------------------------------------------------------------------------------ fitting


def ranking_pairs(features: Sequence[tuple[np.ndarray, int]]) -> tuple[np.ndarray, np.ndarray]:
    """[((len(UP_AXES), F) candidate features, index of the true axis)] -> (X (2M, F), y (2M,)): the
    true candidate's features less each wrong one's, both ways round."""
    rows = [f[true] - f[k] for f, true in features for k in range(len(f)) if k != true]
    X = np.concatenate([rows, -np.asarray(rows)])
    return X, np.repeat([1, 0], len(rows))


def fit_upright(features: Sequence[tuple[np.ndarray, int]], seed: int = 0) -> tuple[np.ndarray, np.ndarray, float, float]:
    """``pairwise_fit.fit_pairwise`` on ``ranking_pairs`` of standardised features -> (weights (F,),
    scale (F,), C, the cross-validated share of clouds whose up axis it finds)."""
    scale = np.concatenate([f for f, _ in features]).std(axis=0)
    scale = np.where(scale > 1e-9, scale, 1.0)
    scaled = [(f / scale, true) for f, true in features]
    w, C, accuracy = fit_pairwise(scaled, ranking_pairs, lambda w, cloud: int((cloud[0] @ w).argmax()) == cloud[1], seed)
    return w, scale, C, accuracy


def fitting_features(segmenter, folders: Sequence[str], clouds: int, seed: int = UP_SEED,
                     points_from: str = "auto", progress: bool = True) -> list[tuple[np.ndarray, int]]:
    """[(candidate features (len(UP_AXES), F), true axis index)] of ``clouds`` randomised clouds per
    folder (train split; ``evaluate.randomised_clouds``), each stood on an axis drawn from the random
    stream ``(seed, folder, i)``, as a file with that up axis holds it."""
    from tqdm import tqdm

    from .evaluate import pick_entries, randomised_clouds
    from .label_space import load_split

    rows = []
    for f, folder in enumerate(folders):
        dataset = load_split(folder, "train")
        entries = pick_entries(dataset, clouds, seed)
        made = randomised_clouds(dataset, entries, UP_POINTS, seed + f, source=points_from)
        for i, (_, cloud, _) in enumerate(tqdm(made, total=len(entries), desc=Path(folder).name,
                                               disable=not progress, mininterval=10)):
            true = int(np.random.default_rng([seed, f, i]).integers(len(UP_AXES)))
            stood = cloud.points @ up_matrix(UP_AXES[true])  # a file whose up axis is UP_AXES[true]
            rows.append((candidate_features(stood, segmenter, seed=i), true))
    return rows


def build_parser() -> argparse.ArgumentParser:
    from structedit.cli_util import add_device_option, make_parser, seed_value

    p = make_parser("python -m segmentation.upright", __doc__.splitlines()[0])
    p.add_argument("--data", nargs="+", required=True, help="StructureNet folders (their train splits)")
    p.add_argument("--points-from", choices=("boxes", "geo", "auto"), default="auto",
                   help="clouds on the part boxes, the <cat>_geo point sets, or (auto) those where a shape has them")
    p.add_argument("--segmenter", default="furniture_segmenter", help="segmenter weights: bundled name or path")
    p.add_argument("--out", required=True, help="the model file to write (.pt)")
    p.add_argument("--clouds", type=int, default=300, help="train-split clouds per folder")
    p.add_argument("--convention-share", type=float, default=CONVENTION_SHARE,
                   help="prior share of files whose up axis is y or z (1/3: every axis alike) (default: 2/3)")
    p.add_argument("--seed", type=seed_value, default=UP_SEED, help="seed of the shapes' pick, the clouds, their axes and the folds")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    add_device_option(p)
    return p


def main(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(list(argv))
    import torch

    from structedit.provenance import command_line, data_fingerprint, invocation, parent_record, run_record

    from .recogniser import weights_digest
    from .segmenter import PartSegmenter, resolve_weights

    log_prior = convention_prior(args.convention_share)
    if args.clouds < FOLDS:
        raise InputError(f"--clouds must be at least {FOLDS}")
    from structedit.cli_util import check_outside, check_weights_output, resolve_device

    for folder in args.data:
        check_outside(folder, out=args.out)
    device = resolve_device(args.device)  # a bad --device fails before any file is read
    torch.set_num_threads(args.threads)
    source = resolve_weights(args.segmenter).resolve()
    if Path(args.out).exists() and Path(args.out).resolve() == source:
        raise InputError(f"--out {args.out} is the segmenter's checkpoint; write the upright model elsewhere")
    check_weights_output(out=args.out)
    segmenter = PartSegmenter.from_pretrained(source).to(device)
    features = fitting_features(segmenter, args.data, args.clouds, args.seed, args.points_from)
    if len(features) < FOLDS:
        raise InputError(f"{', '.join(args.data)}: the train splits give {len(features)} clouds; the fit's "
                         f"{FOLDS}-fold cross-validation needs at least {FOLDS}")
    weights, scale, C, accuracy = fit_upright(features, args.seed)
    provenance = run_record(data=args.data[0], split="train", seed=args.seed, steps=0,
                            schedule="none: a logistic regression on candidate features",
                            invocations=[invocation(command_line("python -m segmentation.upright", argv), 0)],
                            parent=parent_record(source), clouds=args.clouds, C=C, cross_validated=accuracy,
                            convention_share=args.convention_share,
                            more_data=[{"data": d, "data_fingerprint": data_fingerprint(d)[0]} for d in args.data[1:]])
    UprightModel(weights, scale, weights_digest(source), log_prior).save(args.out, provenance)
    print(f"{len(features)} clouds, C {C:g}, up axis found {accuracy:.3f} (cross-validated, without the prior); "
          f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    import sys

    from structedit.cli_util import run_cli

    sys.exit(run_cli("segmentation.upright", main))
