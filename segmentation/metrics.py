"""PartNet's segmentation metrics (reference §C.3), accumulated over a test set.

- ``SemanticIoU``: per class, intersection and union summed over all shapes, points whose ground
  truth is 0 ("other") ignored; part IoU = I / U; mIoU = mean over the classes with a union
  (PartNet's "category mean IoU" over classes 1..C); with ``within``, over one category's classes
  only, as PartNet's per-category models see them (a point given another category's class still
  counts against its true class); accuracy = the share of those points given their true class;
  ``miou_interval``: a bootstrap 95% interval of the mIoU over the shapes.
- ``InstanceAP``: per shape, predictions in decreasing confidence are each matched to the unused
  ground-truth instance of the same label with the largest IoU, computed after removing the
  prediction's points whose ground truth is "other"; IoU > 0.5 (strictly) is a true positive and
  uses that ground truth, otherwise a false positive. Per category, TP/FP of all shapes are sorted
  by confidence into a precision/recall curve; AP = the mean over recall thresholds 0, 0.01, ..., 1
  of the largest precision at recall >= the threshold (101 points; 0 where no recall reaches it).
  Categories without ground truth are left out; mAP = the mean AP of the others; ``map_interval``:
  a bootstrap 95% interval of it over the shapes.
"""
from __future__ import annotations

import numpy as np

IOU_THRESHOLD = 0.5


class SemanticIoU:
    """Accumulates per-class intersection and union over shapes; classes 1..num_classes."""

    def __init__(self, num_classes: int):
        self.num_classes = num_classes
        self.intersection = np.zeros(num_classes + 1)
        self.union = np.zeros(num_classes + 1)
        self.points = 0
        self.shapes: list[tuple[np.ndarray, np.ndarray]] = []  # each update's (intersection, union), (C+1,)

    def update(self, pred: np.ndarray, gt: np.ndarray) -> None:
        """pred, gt: (N,) class ids (gt 0 = other, ignored)."""
        pred, gt = np.asarray(pred).ravel(), np.asarray(gt).ravel()
        keep = gt > 0
        pred, gt = pred[keep], gt[keep]
        size = self.num_classes + 1
        confusion = np.bincount(gt * size + pred, minlength=size * size).reshape(size, size)  # (C+1, C+1)
        hits = np.diag(confusion)
        union = confusion.sum(axis=0) + confusion.sum(axis=1) - hits
        self.intersection += hits
        self.union += union
        self.points += len(gt)
        self.shapes.append((hits.astype(np.float64), union.astype(np.float64)))

    def per_class(self) -> np.ndarray:
        """(C,) IoU of classes 1..C, NaN where a class never occurred."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.union[1:] > 0, self.intersection[1:] / np.maximum(self.union[1:], 1), np.nan)

    def miou(self, within: slice | None = None) -> float:
        """within: a slice of class indices 0..C-1 (one category's classes), None for all."""
        iou = self.per_class()[within if within is not None else slice(None)]
        return float(np.nanmean(iou)) if np.isfinite(iou).any() else float("nan")

    def miou_interval(self, within: slice | None = None, resamples: int = 1000, seed: int = 0) -> list[float] | None:
        """Bootstrap 95% interval of ``miou(within)``: the updates (shapes) drawn with replacement,
        each draw's mIoU from its summed intersections and unions; None without updates."""
        if not self.shapes:
            return None
        within = within if within is not None else slice(None)
        inter = np.stack([i for i, _ in self.shapes])[:, 1:][:, within]  # (S, C)
        union = np.stack([u for _, u in self.shapes])[:, 1:][:, within]
        weights = bootstrap_counts(len(self.shapes), resamples, seed).astype(np.float64)  # (R, S)
        inter, union = weights @ inter, weights @ union  # (R, C)
        with np.errstate(invalid="ignore", divide="ignore"):
            iou = np.where(union > 0, inter / np.maximum(union, 1), np.nan)
        seen = np.isfinite(iou).any(axis=1)
        if not seen.any():
            return None
        lo, hi = np.percentile(np.nanmean(iou[seen], axis=1), [2.5, 97.5])
        return [float(lo), float(hi)]

    def accuracy(self) -> float:
        return float(self.intersection[1:].sum() / self.points) if self.points else float("nan")


def bootstrap_counts(n: int, resamples: int, seed: int) -> np.ndarray:
    """(resamples, n) how often each of n items is drawn in each bootstrap draw of n with replacement
    (seeded: the interval of every metric of one evaluation draws the same shapes)."""
    return np.stack([np.bincount(d, minlength=n) for d in np.random.default_rng(seed).integers(0, n, (resamples, n))])


def mean_interval(values, resamples: int = 1000, seed: int = 0) -> list[float] | None:
    """(n,) per-shape values -> a bootstrap 95% interval [lo, hi] of their mean; None if n = 0."""
    values = np.asarray(values, dtype=np.float64)
    if len(values) == 0:
        return None
    draws = np.random.default_rng(seed).integers(0, len(values), (resamples, len(values)))
    lo, hi = np.percentile(values[draws].mean(axis=1), [2.5, 97.5])
    return [float(lo), float(hi)]


def average_precision(tp: np.ndarray, conf: np.ndarray, n_gt: int) -> float:
    """101-point interpolated AP. tp: (P,) bool per prediction, conf: (P,) its confidence,
    n_gt: ground-truth instances of the category (> 0)."""
    if n_gt <= 0:
        raise ValueError("AP needs at least one ground-truth instance")
    if len(tp) == 0:
        return 0.0
    order = np.argsort(-np.asarray(conf), kind="stable")
    hits = np.asarray(tp, dtype=np.float64)[order]
    tp_sum = np.cumsum(hits)
    fp_sum = np.cumsum(1 - hits)
    recall = tp_sum / n_gt
    precision = tp_sum / (tp_sum + fp_sum)
    ap = 0.0
    for t in np.linspace(0, 1, 101):
        reached = recall >= t - 1e-12
        ap += precision[reached].max() if reached.any() else 0.0
    return ap / 101


def _weighted_ap(tp: np.ndarray, conf: np.ndarray, weight: np.ndarray, n_gt: np.ndarray) -> np.ndarray:
    """``average_precision`` of R draws at once: each draw's predictions are the P predictions
    (tp, conf: (P,)) each repeated ``weight`` (R, P) times, n_gt (R,) (0: AP 0). A repeated true
    positive raises precision and recall together and a repeated false positive lowers precision at
    the same recall, so the curve's points at the end of each prediction's repeats give the same
    envelope as every repeat's. -> (R,)."""
    order = np.argsort(-conf, kind="stable")
    weight = weight[:, order].astype(np.float64)
    tp_sum = np.cumsum(weight * tp[order], axis=1)  # (R, P)
    count = np.cumsum(weight, axis=1)
    precision = np.where(count > 0, tp_sum / np.maximum(count, 1), 0.0)
    recall = tp_sum / np.maximum(n_gt, 1)[:, None]
    envelope = np.maximum.accumulate(precision[:, ::-1], axis=1)[:, ::-1]  # the best precision from here on
    padded = np.concatenate([envelope, np.zeros((len(envelope), 1))], axis=1)  # index P: no recall reaches t
    ap = np.zeros(len(weight))
    for t in np.linspace(0, 1, 101):
        first = (recall < t - 1e-12).sum(axis=1)  # recall is non-decreasing along each row
        ap += padded[np.arange(len(weight)), first]
    return np.where(n_gt > 0, ap / 101, 0.0)


class InstanceAP:
    """Accumulates per-category true/false positives of instance predictions over shapes."""

    def __init__(self, num_classes: int):
        self.num_classes = num_classes
        self.tp = [[] for _ in range(num_classes + 1)]
        self.conf = [[] for _ in range(num_classes + 1)]
        self.n_gt = np.zeros(num_classes + 1, dtype=np.int64)
        self.shape = [[] for _ in range(num_classes + 1)]  # the update (shape) each prediction came from
        self.shape_gt: list[np.ndarray] = []  # per update, (C+1,) its ground-truth instances per class

    def update(self, pred_masks: np.ndarray, pred_labels: np.ndarray, pred_conf: np.ndarray,
               gt_masks: np.ndarray, gt_labels: np.ndarray, gt_other: np.ndarray) -> None:
        """One shape. pred_masks: (P, N) bool, pred_labels: (P,) in 1..C, pred_conf: (P,);
        gt_masks: (G, N) bool, gt_labels: (G,) in 1..C; gt_other: (N,) bool, ground truth "other"."""
        pred_masks = np.asarray(pred_masks, dtype=bool).reshape(len(pred_labels), -1)
        gt_masks = np.asarray(gt_masks, dtype=bool).reshape(len(gt_labels), -1)
        pred_masks = pred_masks & ~np.asarray(gt_other, dtype=bool)[None]
        shape_gt = np.bincount(np.asarray(gt_labels, dtype=np.int64), minlength=self.num_classes + 1)
        self.n_gt += shape_gt
        self.shape_gt.append(shape_gt)
        used = np.zeros(len(gt_labels), dtype=bool)
        inter = pred_masks.astype(np.float64) @ gt_masks.T.astype(np.float64)  # (P, G)
        union = pred_masks.sum(1)[:, None] + gt_masks.sum(1)[None] - inter
        iou = np.where(union > 0, inter / np.maximum(union, 1), 0.0)
        for p in np.argsort(-np.asarray(pred_conf), kind="stable"):
            c = int(pred_labels[p])
            candidates = np.flatnonzero((np.asarray(gt_labels) == c) & ~used)
            hit = False
            if len(candidates):
                best = candidates[np.argmax(iou[p, candidates])]
                if iou[p, best] > IOU_THRESHOLD:
                    used[best] = hit = True
            self.tp[c].append(hit)
            self.conf[c].append(float(pred_conf[p]))
            self.shape[c].append(len(self.shape_gt) - 1)

    def per_class(self) -> np.ndarray:
        """(C,) AP of classes 1..C, NaN for classes without ground truth."""
        return np.array([average_precision(np.array(self.tp[c]), np.array(self.conf[c]), int(self.n_gt[c]))
                         if self.n_gt[c] > 0 else np.nan for c in range(1, self.num_classes + 1)])

    def map(self) -> float:
        ap = self.per_class()
        return float(np.nanmean(ap)) if np.isfinite(ap).any() else float("nan")

    def map_interval(self, resamples: int = 1000, seed: int = 0) -> list[float] | None:
        """Bootstrap 95% interval of ``map``: the updates (shapes) drawn with replacement, each
        draw's precision/recall curves those of the drawn shapes' predictions (a shape drawn twice
        counts twice: its predictions weigh 2); None without updates."""
        shapes = len(self.shape_gt)
        if not shapes:
            return None
        counts = bootstrap_counts(shapes, resamples, seed)
        n_gt = (counts @ np.stack(self.shape_gt)).astype(np.float64)  # (R, C+1) ground-truth instances per draw
        ap_sum, classes_seen = np.zeros(resamples), np.zeros(resamples)
        for c in range(1, self.num_classes + 1):
            seen = n_gt[:, c] > 0
            if self.n_gt[c] == 0:
                continue
            classes_seen += seen
            if not self.tp[c]:
                continue  # AP 0 wherever the class has ground truth
            ap_sum += np.where(seen, _weighted_ap(np.array(self.tp[c]), np.array(self.conf[c]),
                                                  counts[:, np.array(self.shape[c])], n_gt[:, c]), 0.0)
        maps = ap_sum[classes_seen > 0] / classes_seen[classes_seen > 0]
        if not len(maps):
            return None
        lo, hi = np.percentile(maps, [2.5, 97.5])
        return [float(lo), float(hi)]
