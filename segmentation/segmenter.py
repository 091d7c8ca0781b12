"""``PartSegmenter``: a point cloud of any size and scale -> part hierarchy + per-point parts.

``segment(points)`` in numbered steps:

0. yaw (``find_yaw``, unless ``segment(yaw=...)`` gives one): the network was trained on shapes
   turned at most 45 degrees about y, so the cloud is turned to face as they do. The smallest
   rectangle around its x-z footprint gives four candidate turns (its sides along x and z, a
   quarter turn apart); of those, the two opposite candidates that leave the cloud mirror-symmetric
   left to right (``mirror_error``, as every training shape is) when one pair is clearly more so
   (all four otherwise), then one pass of the network at ``YAW_SEARCH_SIZES`` on each of them (one
   batch), and the candidate with the largest mean top semantic probability wins (the segmenter's
   own confidence; on 60 validation clouds, train-split shapes at any yaw, it found the front of 19
   of 20 chairs and 20 of 20 sofas; stools look alike from all four sides). The symmetry first:
   on the real PartNet chair the network alone took a side for the front with 3 of 5 subsample
   seeds (its side and front views score within 0.01). The footprint turns with the cloud, so any
   turn of a cloud gets the same candidates and the same labels. The shape is turned back into the input's frame;
   ``SegmentationResult.yaw`` says by how much;
1. normalise: bounding-box centre to the origin, farthest point at radius 1 (the synthetic shapes
   are unit-sphere normalised with y up, as PartNet; the input must be upright, y up: callers
   turn other up axes first, ``orientation.up_matrix``);
2. subsample ``config.n_points`` points at random (seeded; 4,096 for the bundled network),
   ``passes`` times; a smaller cloud is used whole (padded with repeats only up to the first
   layer's centre count, ``_subsample``);
3. run the network on each subsample: per-point semantics, K + 1 masks, per-mask confidence; every
   input point gets semantic probabilities of its own from each pass (the last feature propagation
   queried at all the input points; copying those of the nearest subsampled point instead gave
   mIoU 0.916 against 0.921 on 150 train-split clouds with the 27,090-step weights; querying every
   pass at the first subsample alone and interpolating the rest, mIoU 0.958 against 0.966 on 90
   held-out 10,000-point clouds, same instances, no faster at one pass), averaged over
   the passes (test-time augmentation; with nearest copies mIoU 0.910 for 4 passes, 0.913 for 8 with the
   15,000-step weights; 8 would take warm ``EditPipeline.generate`` to its 0.5 s budget on one
   thread; with the first, narrower network 0.862 / 0.883 / 0.895 / 0.901 for 1 / 2 / 4 / 8;
   mirrored or yawed passes gave the same as plain ones, within 0.001; the bundled network with
   its local geometry, on the clouds without covered surface: 0.961 / 0.962 for 3 / 4 passes,
   segmentation of 10k points about 0.4 / 0.5 s on one thread, so ``EditPipeline`` runs 3); a
   point's local geometry (``PartSegNet``) comes from its nearest points of the pass's subsample,
   seen or not itself; the instances come from the first pass alone (with the averaged semantics
   they got worse: more spurious fragments);
4. instances: each point goes to its most probable mask; a mask with fewer than ``min_points``
   points is dropped (its points become "other"); a mask's label is the leaf class of largest
   summed semantic probability over its points (PartNet's rule, never "other"); its confidence is
   the network's times its points' mean mask and label probabilities (PartNet ranks by the network's
   alone; on train-split clouds this ranking raised mAP from 0.801 to 0.826). The points of a
   mask whose own most probable class is another one split off as an instance of that class when
   they are at least ``rules.split_share`` of the mask and ``min_points`` (a mask straddling a leg and a
   stretcher becomes both); smaller such fragments become "other";
5. the subsampled points of each instance in small connected components (points within ``rules.link``
   times the subsample's median point spacing linked; fewer than ``min_points``) become "other":
   outliers the network put into a part would otherwise blow up its box; so do the pieces of an
   instance, linked at ``FAR_LINK`` spacings, that hold less than ``FAR_SHARE`` of it (a piece of
   a stretcher in the seat's mask, far below the seat). This runs on the distinct
   subsampled points, so its cost does not grow with the input (on every input point it took 73 s
   for 200k points). (Splitting large components into parts of their own was tried: it raised the
   struct distance.) An instance of fewer than ``rules.fragment_points`` that touches (within a
   link) a larger one of its label joins it (``merge_fragments``: the splinters of a side panel at
   a cabinet's corner, a leg in three pieces). Then every input point takes the instance of
   its nearest subsampled point.
   Instances of the thin back-surface bars, the stretchers and the legs are cut at empty gaps
   across them (``split_parallel``, ``PARALLEL_GAPS``): the network often gives two neighbouring
   bars, or the two side stretchers, one mask (on train-split clouds: stretcher AP 0.47 -> 0.53);
6. ``semantic``: each input point's most probable averaged class, after adding the checkpoint's
   per-class log-probability offsets (``class_offsets``, fitted for mIoU on train-split clouds by
   ``segmentation.calibrate``; zero for an uncalibrated network);
7. one subtype under each OR node of the taxonomy (``hierarchy.one_subtype``: a table base is a
   leg base or a pedestal, not both; on 20 held-out real tables 14 trees named two before); then
   boxes and hierarchy from the instances (``hierarchy.shape_from_instances``) in the normalised
   frame, then mapped back to the input's frame; points the network called "other" (outliers)
   are given the part of their nearest labelled point, so ``point_part`` is always valid.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import torch
from scipy.spatial import cKDTree

from structedit.errors import InputError
from structedit.pretrained import checkpoint_dict, load_checkpoint, save_checkpoint
from structedit.shape import Shape
from .clouds import normalize_points
from .front import FrontModel
from .front import subsample as front_subsample
from .hierarchy import one_subtype, shape_from_instances
from .label_space import SYNTHETIC, LabelSpace
from .network import PartSegNet, SegmenterConfig
from .orientation import footprint_yaw, rotate_shape, yaw_matrix

DEFAULT_WEIGHTS = "segmenter"
PASSES = 4  # network passes over different subsamples; their semantics are averaged
MIN_POINTS = 2  # per 2,048 subsampled points (4 of 4,096), for a mask to count as a part; on 150 train-split
# clouds (15,000-step weights) 5 / 4 / 3 / 2 of 2,048 gave mAP 0.868 / 0.882 / 0.891 / 0.901 and struct_distance
# 0.059 / 0.062 / 0.070 / 0.079: a thin bar often has only a few subsampled points, and a missed part costs AP more
# than a fragment; of 4,096 points, 2 / 3 / 4 gave mAP 0.969 / 0.966 / 0.962 and struct_distance 0.086 / 0.075 / 0.070


@dataclass(frozen=True)
class PartRules:
    """How masks become parts (steps 4-5): ``link``, points closer than this many subsample spacings
    are connected; ``split_share``, a mask's points of another predicted class split off as a part
    of their own above this share of the mask; ``fragment_points``, per 2,048 subsampled points, a
    smaller instance that touches a larger one of its label joins it (``merge_fragments``; 0: none)."""

    link: float = 6.0
    split_share: float = 0.15
    fragment_points: int = 32


RULES = PartRules()  # one set for every vocabulary, chosen on train-split clouds of real structures (RESULTS.md):
# for the furniture segmenter on 60 real structures and 60 of the furniture world (mAP / parts' accuracy / struct
# distance, benchmarks/segmentation_validation.py), link 4 / split share 0.05 / no merging (the rules tuned with the
# synthetic chairs) 0.299 / 0.689 / 0.713 and 0.219 / 0.664 / 0.756; merging splinters under 32 0.300 / 0.689 /
# 0.533 and 0.218 / 0.664 / 0.577 (16: st 0.582 / 0.617, 64: 0.508 / 0.570 with furniture-world mAP 0.213); then
# split share 0.15 and link 6: 0.316 / 0.691 / 0.487 and 0.233 / 0.666 / 0.532. Raising ``min_points`` instead
# dropped small parts (16: furniture-world mAP 0.173). For the chair segmenter fine-tuned on real chairs, on 60
# real train chairs: no merging 0.436 mAP / 0.480 st, these rules 0.442 / 0.349. On the synthetic chairs merging
# cost the synthetic-world segmenter mAP (0.970 -> 0.958: their back bars stand closer than a link).
FAR_LINK, FAR_SHARE = 12.0, 0.2  # linked at this many spacings, a piece under this share of its instance is
# far from the part: on the real PartNet chair scan the seat's mask also took 583 points of two stretchers 0.3
# below it (the seat's box then reached down to them); the scan's holes split the seat itself at a link
PARALLEL_GAPS = {  # label -> the empty gap (unit-sphere units) that separates two parallel parts
    "chair/chair_back/back_surface/back_surface_horizontal_bar": 0.015,
    "chair/chair_back/back_surface/back_surface_vertical_bar": 0.03,
    "chair/chair_base/bar_stretcher": 0.04,
    "chair/chair_base/leg": 0.04,
}
GAP_RATIO = 1.5  # ... and wider than this many times the thickest piece it leaves
YAW_STEPS = 4  # candidate yaws of the search: the footprint's axes turned by k quarter turns
MIRROR_MARGIN = 0.2  # one pair of opposite candidates wins on symmetry when its mirror error is this much smaller
OBLONG = 1.1  # a footprint this many times longer than wide has a long side (``LabelSpace.wide``)
YAW_SEARCH_SIZES = (2048, (512, 128), (16, 16))  # points, centres, neighbours of the search's passes: the
# training sizes; on 60 validation clouds (train-split shapes, any yaw) they found the front of 95% of the chairs
# at a third of the cost of the full sizes (1,024 points: 100%, but sofas 85% against 100%)


@dataclass
class SegmentationResult:
    """shape: the recovered hierarchy in the input's frame;
    point_part: (N,) index into ``shape.parts()`` (pre-order) of each point's leaf (always valid);
    semantic: (N,) taxonomy semantic id of each point's leaf label by the semantic head (PartNet's
    semantic segmentation, never "other"; it may differ from the label of the point's part);
    semantic_prob: (N, C) the semantic head's probability of each leaf class (``PartSegmenter.classes``
    order) averaged over the passes; with the "other" class's share the rows sum to 1;
    instance: (N,) index into ``shape.leaves()`` of each point's leaf, -1 for the points of no part
    (the network's "other", stray points: outliers; they still have a ``point_part``);
    confidence: (L,) the network's confidence of each leaf in ``shape.leaves()`` order;
    yaw: the turn about y (radians) that took the input into the frame the network saw
    (``yaw_matrix(yaw) @ p``); the shape is mapped back, so it is in the input's frame all the same;
    yaw_scores: (YAW_STEPS,) the search's score of each candidate yaw (empty without a search);
    features: (G,) the network's global feature of the first pass (what ``recogniser`` compares)."""

    shape: Shape
    point_part: np.ndarray
    semantic: np.ndarray
    semantic_prob: np.ndarray
    instance: np.ndarray
    confidence: np.ndarray
    yaw: float = 0.0
    yaw_scores: np.ndarray = field(default_factory=lambda: np.zeros(0))
    features: np.ndarray = field(default_factory=lambda: np.zeros(0))


def resolve_weights(name_or_path: str | os.PathLike | None) -> Path:
    """A checkpoint path, or a bundled name under ``segmentation/weights`` (default ``segmenter``)."""
    from structedit.pretrained import resolve_checkpoint

    return resolve_checkpoint(DEFAULT_WEIGHTS if name_or_path is None else name_or_path, "segmentation", "segmenter weights")


def load_weights(model: PartSegNet, checkpoint: str | os.PathLike | dict) -> None:
    """Load a segmenter checkpoint's weights (a path, a bundled name or the read dict) into ``model``
    as float32; ValueError if its widths differ from the model's."""
    read = isinstance(checkpoint, dict)
    data = checkpoint if read else load_checkpoint(resolve_weights(checkpoint), "PartSegNet")
    try:
        model.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in data["model"].items()})
    except RuntimeError:
        raise InputError(f"{'checkpoint' if read else checkpoint}: weights of other widths than this network's") from None


def mirror_error(points: np.ndarray) -> float:
    """points (n, 3) -> the mean distance of their mirror image in x (x -> -x about the middle of
    their x extent) to them, over their extent: 0 for a cloud symmetric left to right."""
    mid = (points[:, 0].min() + points[:, 0].max()) / 2
    mirrored = points * [-1, 1, 1] + [2 * mid, 0, 0]
    return float(cKDTree(points).query(mirrored)[0].mean() / max(np.ptp(points, axis=0).max(), 1e-12))


def drop_stray_points(points: np.ndarray, instance: np.ndarray, radius: float, min_size: float,
                      share: float = 0.0) -> np.ndarray:
    """Set to -1 the points of each instance that lie in one of its small connected components.

    points: (N, 3); instance: (N,) ids (-1 = none). Points closer than ``radius`` are linked;
    components with fewer than ``min_size`` points, or than ``share`` of their instance's points,
    are dropped (never an instance's largest).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    out = instance.copy()
    for i in np.unique(instance[instance >= 0]):
        idx = np.flatnonzero(instance == i)
        pairs = cKDTree(points[idx]).query_pairs(radius, output_type="ndarray")
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(idx), len(idx)))
        comp = connected_components(graph, directed=False)[1]
        sizes = np.bincount(comp)
        small = (sizes < max(min_size, share * len(idx))) & (np.arange(len(sizes)) != sizes.argmax())
        out[idx[small[comp]]] = -1
    return out


def merge_fragments(points: np.ndarray, instance: np.ndarray, labels: list[int], radius: float,
                    max_size: float) -> np.ndarray:
    """Give each small instance (fewer than ``max_size`` points) that touches a larger instance of
    the same label (a point within ``radius``) to that instance, smallest first: the splinters of a
    panel or a leg rejoin it, while a small part of its own kind (a handle, a caster) stays.

    points: (N, 3); instance: (N,) ids (-1 = none); labels: the label of each id -> new ids (N,).
    """
    out = instance.copy()
    ids, sizes = np.unique(instance[instance >= 0], return_counts=True)
    for i in ids[np.argsort(sizes, kind="stable")]:
        idx = np.flatnonzero(out == i)
        if len(idx) >= max_size:
            break  # the rest are larger
        rest, counts = np.unique(out[out >= 0], return_counts=True)
        larger = rest[(counts > len(idx)) & (np.asarray(labels)[rest] == labels[i])]
        if len(larger) == 0:
            continue
        others = np.flatnonzero(np.isin(out, larger))
        dist, near = cKDTree(points[others]).query(points[idx], distance_upper_bound=radius)
        touched = out[others[near[np.isfinite(dist)]]]
        if len(touched):
            out[idx] = np.bincount(touched).argmax()
    return out


def split_parallel(points: np.ndarray, instance: np.ndarray, labels: list[int], gaps: dict[int, float],
                   min_size: float) -> tuple[np.ndarray, np.ndarray]:
    """Split instances made of several parallel parts (bars, legs) at empty gaps across them.

    For an instance whose label has a gap threshold in ``gaps``, its points are taken in its box's
    frame; along each of the two short axes, sorted coordinates further apart than the threshold
    cut the instance (the axis with the widest gap wins). Pieces smaller than ``min_size`` points
    become -1. points: (N, 3); instance: (N,) ids (-1 = none).
    Returns (new instance ids (N,), source instance of each new id (I',)).
    """
    from structedit.quaternion import quat_to_matrix

    from .boxes import fit_obb

    out = np.full_like(instance, -1)
    source: list[int] = []
    for i in range(len(labels)):
        idx = np.flatnonzero(instance == i)
        if len(idx) == 0:
            continue
        pieces = [idx]
        if labels[i] in gaps and len(idx) >= 2 * min_size:
            box = fit_obb(points[idx])
            local = (points[idx] - box[:3]) @ quat_to_matrix(box[6:10])  # (P, 3)
            best, cuts = 0.0, None
            for axis in np.argsort(box[3:6])[:2]:
                coord = np.sort(local[:, axis])
                step = np.diff(coord)
                wide = np.flatnonzero(step > gaps[labels[i]])
                if len(wide) == 0:
                    continue
                bounds = np.concatenate([[0], wide + 1, [len(coord)]])
                thickest = max(coord[b - 1] - coord[a] for a, b in zip(bounds[:-1], bounds[1:]))
                if step[wide].min() > GAP_RATIO * thickest and step[wide].max() > best:
                    best, cuts = step[wide].max(), (axis, (coord[wide] + coord[wide + 1]) / 2)
            if cuts is not None:
                group = np.searchsorted(cuts[1], local[:, cuts[0]])
                pieces = [idx[group == g] for g in range(len(cuts[1]) + 1)]
        big = [p for p in pieces if len(p) >= min_size] or [max(pieces, key=len)]
        for p in big:
            out[p] = len(source)
            source.append(i)
    return out, np.asarray(source, dtype=np.int64)


class PartSegmenter:
    """The trained network plus the post-processing that turns its masks into a ``Shape``."""

    def __init__(self, model: PartSegNet, label_space: LabelSpace = SYNTHETIC, min_points: int | None = None,
                 passes: int = PASSES, class_offsets: np.ndarray | None = None, front: FrontModel | None = None):
        self.model = model.eval()
        self.config: SegmenterConfig = model.config
        self.label_space = label_space
        self.classes = label_space.classes
        if len(self.classes) != self.config.num_classes:
            raise ValueError(f"the network has {self.config.num_classes} classes, its label space "
                             f"({', '.join(label_space.categories)}) {len(self.classes)} leaf labels")
        self.min_points = min_points or max(MIN_POINTS, round(MIN_POINTS * self.config.n_points / 2048))
        self.rules = RULES  # steps 4-5
        if passes < 1:
            raise ValueError(f"passes must be at least 1, got {passes}")
        self.passes = passes
        offsets = np.zeros(len(self.classes)) if class_offsets is None else np.asarray(class_offsets, dtype=np.float64)
        if offsets.shape != (len(self.classes),) or not np.isfinite(offsets).all():
            raise ValueError(f"class_offsets must be {len(self.classes)} finite numbers, got shape {offsets.shape}")
        self.class_offsets = offsets  # (C,) added to the semantic log-probabilities (``segmentation.calibrate``)
        self.front = front  # which side faces the front, for the categories it knows (``segmentation.front``)
        self._search_net: PartSegNet | None = None  # the network at ``YAW_SEARCH_SIZES``, made when first used

    @classmethod
    def from_pretrained(cls, name_or_path: str | os.PathLike | None = None) -> "PartSegmenter":
        """Load weights (``torch.load(weights_only=True)``): a path or a bundled name."""
        data = load_checkpoint(resolve_weights(name_or_path), "PartSegNet")
        model = PartSegNet(SegmenterConfig.from_dict(data["config"]))
        load_weights(model, data)
        offsets = data.get("class_offsets")
        space = LabelSpace.from_dict(data["label_space"]) if "label_space" in data else SYNTHETIC
        front = data.get("front_weights")
        return cls(model, space, class_offsets=None if offsets is None else torch.as_tensor(offsets).numpy(),
                   front=FrontModel({c: w.numpy() for c, w in front.items()}) if front else None)

    def resized(self, n_points: int | None = None, centres: tuple[int, int] | None = None,
                k: tuple[int, int] | None = None) -> "PartSegmenter":
        """A segmenter with the same weights, offsets and passes that subsamples ``n_points`` and
        whose set abstractions use other centre and neighbour counts (sizes, not widths: no weight
        depends on them); its ``min_points`` is the default for its subsample."""
        model = PartSegNet(self.config.resized(n_points, centres, k))
        model.load_state_dict(self.model.state_dict())
        return PartSegmenter(model, self.label_space, passes=self.passes, class_offsets=self.class_offsets,
                             front=self.front)

    def save_pretrained(self, path: str | os.PathLike, half: bool = True, **extra) -> None:
        """Write config, weights, class offsets and front model (``extra``: more entries, e.g. ``provenance``)."""
        front = {c: torch.as_tensor(w, dtype=torch.float32) for c, w in self.front.weights.items()} if self.front else {}
        save_checkpoint(path, checkpoint_dict(self.model, self.config.to_dict(), half=half,
                                              class_offsets=torch.as_tensor(self.class_offsets, dtype=torch.float32),
                                              label_space=self.label_space.to_dict(), front_weights=front, **extra))

    @property
    def device(self) -> torch.device:
        return next(self.model.parameters()).device

    def to(self, device: torch.device | str) -> "PartSegmenter":
        """Move the network to ``device`` (in place; returns self). Inputs and outputs stay numpy."""
        self.model.to(device)
        self._search_net = None
        return self

    @torch.no_grad()
    def predict(self, points: np.ndarray, first: np.ndarray) -> tuple[np.ndarray, ...]:
        """points: (N, 3) one normalised cloud; first: (P, n) indices of P subsamples of it, run as one
        batch -> for every point the semantic probabilities of each pass (P, N, C+1); for the first
        subsample's points its semantic probabilities (n, C+1), mask probabilities (n, K+1), the mask
        confidences (K,) and the first pass's global feature (G,). Each head runs only where its
        output is used."""
        cloud = torch.as_tensor(points, dtype=torch.float32, device=self.device)
        seen = cloud[torch.as_tensor(first, device=self.device)]  # (P, n, 3)
        xyz1, h1, g = self.model.encode(seen)
        feats = self.model.point_features(seen, xyz1, h1, cloud.expand(len(first), -1, -1))  # (P, N, F)
        point_sems = self.model.sem_head(feats).softmax(-1)  # (P, N, C+1)
        sub = torch.as_tensor(first[0], device=self.device)
        mask_prob = self.model.mask_head(feats[0, sub]).softmax(-1)  # (n, K+1)
        conf = torch.sigmoid(self.model.conf_head(g[:1]))[0]  # (K,)
        return tuple(t.cpu().numpy() for t in (point_sems, point_sems[0, sub], mask_prob, conf, g[0]))

    def semantic_probabilities(self, points: np.ndarray, seed: int = 0) -> np.ndarray:
        """points: (N, 3) -> (N, C) ``SegmentationResult.semantic_prob``, without the instances
        and the hierarchy (steps 1-3 alone: what ``segmentation.calibrate`` fits to)."""
        net_points, _, _ = self._normalised(points)
        point_sems, *_ = self.predict(net_points, self._subsamples(len(net_points), seed))  # (P, N, C+1), ...
        return point_sems.mean(axis=0)[:, 1:]

    @staticmethod
    def _checked(points: np.ndarray) -> np.ndarray:
        """points as an (N, 3) float64 array, N >= 1, finite; InputError (a ValueError) otherwise."""
        try:
            points = np.asarray(points, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise InputError(f"expected an (N, 3) array of points: {e}") from None
        if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
            raise InputError(f"expected an (N, 3) array of points with N >= 1, got shape {points.shape}")
        if not np.isfinite(points).all():
            raise InputError("points hold NaN or infinite coordinates")
        return points

    @classmethod
    def _normalised(cls, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Step 1 on points (N, 3) -> (normalised float32 (N, 3), centre (3,), scale)."""
        return normalize_points(cls._checked(points))

    def _subsamples(self, count: int, seed: int) -> np.ndarray:
        """Step 2: (passes, n) indices, seeded."""
        rng = np.random.default_rng(seed)
        return np.stack([self._subsample(count, rng) for _ in range(self.passes)])

    def _search_network(self) -> PartSegNet:
        """The network of the yaw search: this one at ``YAW_SEARCH_SIZES`` (made when first used), or
        this one itself when it is no larger."""
        if self._search_net is None and self.config.n_points > YAW_SEARCH_SIZES[0]:
            self._search_net = PartSegNet(self.config.resized(*YAW_SEARCH_SIZES)).to(self.device).eval()
            self._search_net.load_state_dict(self.model.state_dict())
        return self._search_net or self.model

    @torch.no_grad()
    def yaw_scores(self, points: np.ndarray, yaws: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """points: (n, 3) the search's subsample of an upright cloud (``_search_subsample``); yaws:
        (Y,) candidate turns about y -> (Y,) the network's certainty of each turned copy (the mean
        over the points of the largest semantic probability; one pass each at ``YAW_SEARCH_SIZES``,
        all in one batch) and the semantic probabilities behind it (Y, n, C+1)."""
        net = self._search_network()
        turned = np.stack([self._normalised(points @ yaw_matrix(y).T)[0] for y in yaws])  # (Y, n, 3)
        seen = torch.as_tensor(turned, device=self.device)
        xyz1, h1, _ = net.encode(seen)
        sems = net.sem_head(net.point_features(seen, xyz1, h1, seen)).softmax(-1)  # (Y, n, C+1)
        return sems.max(-1).values.mean(-1).cpu().numpy(), sems.cpu().numpy()

    def _search_subsample(self, count: int, seed: int) -> np.ndarray:
        """(n,) indices of the points of a cloud of ``count`` that the yaw search sees, seeded."""
        n = self._search_network().config.n_points
        first = np.random.default_rng(seed).permutation(count)[:n]
        return first if len(first) == n else self._subsample(count, np.random.default_rng(seed))

    def find_yaw(self, points: np.ndarray, seed: int = 0, category: str | None = None) -> tuple[float, np.ndarray]:
        """The turn about y that takes an upright cloud (N, 3) into the network's frame: the
        footprint's axes lined up with x and z (``footprint_yaw``), then of its ``YAW_STEPS``
        quarter turns the two opposite ones that leave the cloud more mirror-symmetric left to right
        (all four when neither pair clearly does) or, for a ``category`` whose front is its long side
        (``LabelSpace.wide``: cabinets, tables), the two that put an oblong footprint (``OBLONG``)
        long side to the front, and of those the one the network is most certain of
        (``yaw_scores``), or, for a ``category`` that ``front`` knows, that one or its half turn as
        the front model says -> (yaw, scores (YAW_STEPS,), NaN for a turn not scored)."""
        return self.search_yaw(points, seed, category)[:2]

    def search_yaw(self, points: np.ndarray, seed: int = 0,
                   category: str | None = None) -> tuple[float, np.ndarray, np.ndarray]:
        """``find_yaw``'s (yaw, scores) and the search network's semantic probabilities of the
        chosen turn's subsample (n, C+1)."""
        base = footprint_yaw(points)
        yaws = base + np.arange(YAW_STEPS) * (2 * np.pi / YAW_STEPS)
        seen = points[self._search_subsample(len(points), seed)]
        extent = np.ptp(seen @ yaw_matrix(yaws[0]).T, axis=0)  # (3,) after the first candidate
        if category in self.label_space.wide and max(extent[0], extent[2]) >= OBLONG * min(extent[0], extent[2]):
            pair = [0, 2] if extent[0] > extent[2] else [1, 3]
        else:
            # the training shapes are mirror images of themselves left to right (x -> -x); a half turn
            # leaves a cloud's mirror error as it is, so two candidates tell both pairs apart
            sides = np.array([mirror_error(seen @ yaw_matrix(y).T) for y in yaws[:2]])  # (2,)
            pair = [0, 2] if sides[0] <= sides[1] * (1 - MIRROR_MARGIN) else [1, 3] \
                if sides[1] <= sides[0] * (1 - MIRROR_MARGIN) else list(range(YAW_STEPS))
        scores = np.full(YAW_STEPS, np.nan)
        scores[pair], sems = self.yaw_scores(seen, yaws[pair])
        best = int(scores[pair].argmax())
        if self.front is not None and category in self.front:  # the front model judges best and its half turn
            cloud = front_subsample(points, seed)
            back = pair.index((pair[best] + 2) % YAW_STEPS)
            frames = [normalize_points(cloud @ yaw_matrix(yaws[pair[k]]).T)[0] for k in (best, back)]
            best = best if self.front.margin(category, *frames) >= 0 else back
        return float(np.angle(np.exp(1j * yaws[pair[best]]))), scores, sems[best]

    @torch.no_grad()
    def classify(self, points: np.ndarray, seed: int = 0) -> tuple[str, float]:
        """(category, yaw) of an upright cloud (N, 3) without segmenting it: the yaw search
        (``find_yaw``); the category whose classes hold the most probability in the search's pass
        over the chosen turn (``LabelSpace.category_of``); a wide category's yaw is searched again
        with its prior (``find_yaw``). About a quarter of ``segment``'s time on 10,000 points;
        ``segment(points, yaw=yaw, category=category)`` goes on from it."""
        return self._classify(self._checked(points), seed)[:2]

    def _classify(self, points: np.ndarray, seed: int) -> tuple[str, float, np.ndarray]:
        """``classify``'s (category, yaw) and the yaw search's scores (YAW_STEPS,)."""
        yaw, scores, sems = self.search_yaw(points, seed, None)
        category = self.label_space.category_of(sems[:, 1:])
        if category in self.label_space.wide:
            yaw, scores = self.find_yaw(points, seed, category)
        return category, yaw, scores

    @torch.no_grad()
    def features(self, points: np.ndarray, seed: int = 0, yaw: float | None = None) -> np.ndarray:
        """points (N, 3) -> (G,) ``SegmentationResult.features`` without the segmentation: the global
        feature of the first pass, after the yaw search when ``yaw`` is None."""
        points = self._checked(points)
        if yaw is None:
            yaw, _ = self.find_yaw(points, seed)
        net_points, _, _ = normalize_points(points @ yaw_matrix(yaw).T)
        first = self._subsamples(len(points), seed)[:1]
        seen = torch.as_tensor(net_points, device=self.device)[torch.as_tensor(first, device=self.device)]
        return self.model.encode(seen)[2][0].cpu().numpy()

    def segment(self, points: np.ndarray, seed: int = 0, yaw: float | None = None,
                category: str | None = None) -> SegmentationResult:
        """points: (N, 3), any count, scale and turn about y, y up -> ``SegmentationResult`` in
        the input's frame. ``yaw`` None searches the turn (``find_yaw``; with ``category`` None
        too, ``classify`` finds both); a number uses that one (0: the cloud as given, facing as the
        training shapes). ``category`` (a root label of the label space) None: the one the network
        finds (``LabelSpace.category_of``); else that one."""
        points = self._checked(points)
        if category is not None and category not in self.label_space.categories:
            raise InputError(f"the segmenter knows {', '.join(self.label_space.categories)}, not {category}")
        scores = np.zeros(0)
        if yaw is None and category is None:
            category, yaw, scores = self._classify(points, seed)
        elif yaw is None:
            yaw, scores = self.find_yaw(points, seed, category)
        if yaw == 0:
            return replace(self._segment_upright(points, seed, category), yaw_scores=scores)
        turn = yaw_matrix(yaw)
        result = self._segment_upright(points @ turn.T, seed, category)
        return replace(result, shape=rotate_shape(result.shape, turn.T), yaw=float(yaw), yaw_scores=scores)

    def _segment_upright(self, points: np.ndarray, seed: int, category: str | None = None) -> SegmentationResult:
        """Steps 1-7 of the module docstring on checked points (N, 3) in the network's frame."""
        # 1-3. normalise, subsample, network on all passes in one batch
        net_points, centre, scale = normalize_points(points)  # float32 for the network
        norm = (points - centre) / scale  # float64 for the boxes
        subs = self._subsamples(len(points), seed)
        point_sems, sem_prob, mask_prob, conf, features = self.predict(net_points, subs)
        point_sem = point_sems.mean(axis=0)  # (N, C+1) the semantics of every point averaged over the passes
        category = category or self.label_space.category_of(point_sem[:, 1:])
        taxonomy = self.label_space.taxonomy(category)
        point_sem, sem_prob = (self._within(p, category) for p in (point_sem, sem_prob))
        distinct, first, inverse = np.unique(subs[0], return_index=True, return_inverse=True)
        sub_points, sub_tree = norm[distinct], cKDTree(norm[distinct])
        nearest = first[sub_tree.query(norm)[1]]  # (N,) positions in subs[0]
        # 4. instances on the subsample, less their small detached pieces (on the distinct
        # subsampled points, so that the cost does not grow with the input's size)
        inst_sub, labels, inst_conf = self._instances(sem_prob, mask_prob, conf)
        spacing = float(np.median(sub_tree.query(sub_points, 2)[0][:, 1]))
        link, fragment = self.rules.link * spacing, self.rules.fragment_points * self.config.n_points / 2048
        inst_sub = drop_stray_points(sub_points, inst_sub[first], link, self.min_points)
        inst_sub = drop_stray_points(sub_points, inst_sub, FAR_LINK * spacing, self.min_points, FAR_SHARE)
        inst_sub = merge_fragments(sub_points, inst_sub, labels, link, fragment)[inverse]
        # 5. every input point takes its nearest subsampled point's instance
        instance = inst_sub[nearest]
        min_size = self.min_points * max(1.0, len(points) / self.config.n_points)  # at the subsample's density
        gaps = {c + 1: PARALLEL_GAPS[p] for c, p in enumerate(self.classes) if p in PARALLEL_GAPS}
        instance, source = split_parallel(norm, instance, labels, gaps, min_size)
        labels, inst_conf = [labels[i] for i in source], inst_conf[source]
        labels = one_subtype(labels, instance, point_sem, self.classes, taxonomy)
        # 6-7. semantics of every point, hierarchy mapped back to the input frame
        shape, point_part = shape_from_instances(norm, instance, [self.classes[c - 1] for c in labels], taxonomy,
                                                 self.label_space.repeated, self.label_space.unique)
        for _, part in shape.walk():
            box = part.box.copy()
            box[:3] = box[:3] * scale + centre
            box[3:6] *= scale
            part.box = box
        labelled = np.flatnonzero(point_part >= 0)
        if len(labelled) < len(points):
            _, near = cKDTree(norm[labelled]).query(norm[point_part < 0])
            point_part[point_part < 0] = point_part[labelled[near]]
        parts = shape.parts()
        leaf_of_part = np.full(len(parts), -1)
        leaf_parts = [k for k, p in enumerate(parts) if p.is_leaf]
        leaf_of_part[leaf_parts] = np.arange(len(leaf_parts))
        confidence = np.zeros(len(leaf_parts))
        for i in range(len(labels)):
            hit = point_part[instance == i]
            if len(hit):
                leaf = leaf_of_part[hit[0]]
                confidence[leaf] = max(confidence[leaf], inst_conf[i])
        class_ids = np.array([taxonomy.id(c) if c in taxonomy else -1 for c in self.classes])
        semantic_prob = point_sem[:, 1:]
        semantic = class_ids[self.calibrated_classes(semantic_prob)]
        return SegmentationResult(shape, point_part, semantic, semantic_prob,
                                  np.where(instance >= 0, leaf_of_part[point_part], -1), confidence,
                                  features=features)

    def _within(self, probs: np.ndarray, category: str) -> np.ndarray:
        """probs: (N, C+1) -> the same with the classes of other categories set to zero, rows
        renormalised (a no-op for a one-category label space)."""
        if len(self.label_space.categories) == 1:
            return probs
        keep = np.zeros(probs.shape[1], dtype=bool)
        keep[0] = True
        span = self.label_space.class_range(category)
        keep[span.start + 1:span.stop + 1] = True
        probs = np.where(keep, probs, 0.0)
        return probs / probs.sum(axis=1, keepdims=True).clip(1e-12)

    def calibrated_classes(self, semantic_prob: np.ndarray) -> np.ndarray:
        """semantic_prob: (N, C) -> (N,) index into ``classes`` of the largest log-probability plus
        ``class_offsets``."""
        with np.errstate(divide="ignore"):
            return (np.log(semantic_prob) + self.class_offsets).argmax(axis=1)

    def _subsample(self, count: int, rng: np.random.Generator) -> np.ndarray:
        """Indices of the points the network sees, in random order: ``config.n_points`` of them;
        all of a smaller cloud, plus repeats only up to the first layer's centre count.

        Repeating points up to ``n_points`` collapses the k-NN groups onto copies: on held-out
        clouds of 600 points that gave mIoU 0.49 against 0.81 with the distinct points alone
        (300 points: 0.13 against 0.60 padded to 512).
        """
        n = self.config.n_points
        if count >= n:
            return rng.permutation(count)[:n]
        pad = max(0, self.config.centres[0] - count)
        return rng.permutation(np.concatenate([np.arange(count), rng.integers(count, size=pad)]))

    def _instances(self, sem_prob: np.ndarray, mask_prob: np.ndarray, conf: np.ndarray):
        """-> instance id per subsampled point (n,) (-1 = other), label (1..C) and confidence per
        instance: the mask's confidence times its points' mean mask and label probabilities.
        Falls back to one instance per predicted class when no mask is valid."""
        k = mask_prob.shape[1] - 1
        assign = mask_prob.argmax(axis=1)
        point_class = sem_prob[:, 1:].argmax(axis=1) + 1
        instance = np.full(len(assign), -1, dtype=np.int64)
        labels, confs = [], []
        for m in range(k):
            idx = np.flatnonzero(assign == m)
            if len(idx) < self.min_points:
                continue
            main = int(sem_prob[idx, 1:].sum(axis=0).argmax()) + 1
            for c in np.unique(point_class[idx]):
                piece = idx[point_class[idx] == c]
                if c == main or (len(piece) >= self.min_points and len(piece) >= self.rules.split_share * len(idx)):
                    instance[piece] = len(labels)
                    labels.append(int(c))
                    certainty = mask_prob[piece, m].mean() * sem_prob[piece, c].mean()  # m is their argmax
                    confs.append(float(conf[m] * certainty))
        if not labels:  # degenerate output: one part per predicted class
            for c in np.unique(point_class):
                instance[point_class == c] = len(labels)
                labels.append(int(c))
                confs.append(0.0)
        return instance, labels, np.asarray(confs)
