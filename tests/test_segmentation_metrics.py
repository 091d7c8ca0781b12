"""PartNet's metrics against hand-computed cases."""
import numpy as np
import pytest

from segmentation.metrics import InstanceAP, SemanticIoU, _weighted_ap, average_precision, mean_interval


def test_semantic_iou_accumulates_over_shapes_and_ignores_other():
    m = SemanticIoU(3)
    m.update(np.array([1, 1, 2, 2]), np.array([1, 2, 2, 0]))  # last point: gt other, ignored
    m.update(np.array([3, 1]), np.array([3, 3]))
    # class 1: I=1 (pt0), U = {pt0, pt1, shape2 pt1} = 3; class 2: I=1, U=2; class 3: I=1, U=2
    assert np.allclose(m.per_class(), [1 / 3, 1 / 2, 1 / 2])
    assert np.isclose(m.miou(), (1 / 3 + 1 / 2 + 1 / 2) / 3)


def test_a_categorys_miou_averages_its_own_classes_and_still_counts_points_given_others():
    m = SemanticIoU(4)  # classes 1-2: one category, 3-4: another
    m.update(np.array([1, 1, 4, 2]), np.array([1, 1, 2, 2]))  # a class-2 point given class 4
    assert np.isclose(m.miou(), (1 + 1 / 2 + 0) / 3)  # class 4 has a union, IoU 0
    assert np.isclose(m.miou(within=slice(0, 2)), (1 + 1 / 2) / 2)  # class 2 still pays for the point
    assert np.isclose(m.accuracy(), 3 / 4)


def test_semantic_iou_skips_absent_classes():
    m = SemanticIoU(4)
    m.update(np.array([1, 1]), np.array([1, 1]))
    assert np.isnan(m.per_class()[1:]).all() and m.miou() == 1.0


def test_miou_interval_resamples_the_shapes():
    same = SemanticIoU(2)
    for _ in range(5):
        same.update(np.array([1, 2, 2]), np.array([1, 1, 2]))  # every shape alike: no spread
    lo, hi = same.miou_interval(resamples=200)
    assert np.isclose(lo, same.miou()) and np.isclose(hi, same.miou())
    mixed = SemanticIoU(2)
    mixed.update(np.array([1, 1, 2, 2]), np.array([1, 1, 2, 2]))  # right
    mixed.update(np.array([2, 2, 1, 1]), np.array([1, 1, 2, 2]))  # every point wrong
    lo, hi = mixed.miou_interval(resamples=500, seed=3)
    assert np.isclose(lo, 0.0) and np.isclose(hi, 1.0) and lo <= mixed.miou() <= hi  # a draw of one kind only
    assert mixed.miou_interval(slice(0, 1), resamples=500, seed=3) == [lo, hi]  # class 1 alone: the same draws
    assert SemanticIoU(2).miou_interval() is None


def test_map_interval_resamples_the_shapes():
    gt = np.array([[True, True, False, False], [False, False, True, True]])
    right = (gt, np.array([1, 2]), np.array([0.9, 0.8]))  # both instances found
    wrong = (gt[::-1], np.array([1, 2]), np.array([0.9, 0.8]))  # each mask given the other's label
    same = InstanceAP(2)
    for _ in range(4):
        same.update(*right, gt, np.array([1, 2]), np.zeros(4, bool))
    assert same.map_interval(200) == [same.map(), same.map()] == [1.0, 1.0]
    mixed = InstanceAP(2)
    for pred in (right, wrong):
        mixed.update(*pred, gt, np.array([1, 2]), np.zeros(4, bool))
    lo, hi = mixed.map_interval(500, seed=1)
    assert np.isclose(lo, 0.0) and np.isclose(hi, 1.0) and lo < mixed.map() < hi
    assert InstanceAP(2).map_interval() is None


def test_weighted_ap_is_the_ap_of_the_repeated_predictions():
    rng = np.random.default_rng(4)
    for _ in range(20):
        p = int(rng.integers(1, 12))
        tp, conf = rng.random(p) < 0.5, rng.integers(0, 4, p) / 4  # tied confidences too
        weight = rng.integers(0, 3, (5, p))
        n_gt = rng.integers(0, 6, 5) + tp @ weight.T  # at least the true positives drawn; 0 possible
        got = _weighted_ap(tp, conf, weight, n_gt.astype(float))
        for r in range(5):
            keep = np.repeat(np.arange(p), weight[r])
            want = average_precision(tp[keep], conf[keep], int(n_gt[r])) if n_gt[r] > 0 else 0.0
            assert np.isclose(got[r], want), (r, got[r], want)


def test_mean_interval_brackets_the_mean():
    values = np.random.default_rng(0).normal(size=400)
    lo, hi = mean_interval(values, 1000, seed=1)
    assert lo < values.mean() < hi and 0.1 < hi - lo < 0.3  # about 2 x 1.96 / sqrt(400)
    assert mean_interval([], 10) is None and mean_interval([2.0, 2.0], 10) == [2.0, 2.0]


def test_average_precision_101_points():
    # sorted by confidence: TP, FP, TP with 2 GT: precision 1, .5, .667 at recall .5, .5, 1
    ap = average_precision(np.array([True, False, True]), np.array([0.9, 0.8, 0.7]), 2)
    expected = (51 * 1.0 + 50 * (2 / 3)) / 101
    assert np.isclose(ap, expected)
    assert average_precision(np.array([], bool), np.array([]), 3) == 0.0
    assert np.isclose(average_precision(np.array([True]), np.array([0.5]), 2), 51 / 101)
    with pytest.raises(ValueError):
        average_precision(np.array([True]), np.array([1.0]), 0)


def test_instance_ap_matching_rules():
    ap = InstanceAP(2)
    gt = np.zeros((2, 10), bool)
    gt[0, :5] = True
    gt[1, 5:] = True
    other = np.zeros(10, bool)
    other[9] = True
    pred = np.zeros((3, 10), bool)
    pred[0, :3] = True  # IoU 3/5 = 0.6 with gt0 -> TP
    pred[1, :5] = True  # same gt, already used -> FP
    pred[2, 5:10] = True  # class 2 gt1 IoU: point 9 is "other" and removed -> 4/5 = 0.8 -> TP
    ap.update(pred, np.array([1, 1, 2]), np.array([0.9, 0.5, 0.7]), gt, np.array([1, 2]), other)
    assert ap.tp[1] == [True, False] and ap.tp[2] == [True]
    assert np.allclose(ap.per_class(), [1.0, 1.0])


def test_instance_ap_threshold_is_strict_and_missing_gt_counts():
    ap = InstanceAP(2)
    gt = np.zeros((2, 4), bool)
    gt[0, :2] = True
    gt[1, 2:] = True
    pred = np.zeros((1, 4), bool)
    pred[0, :1] = True  # IoU exactly 0.5 -> FP
    ap.update(pred, np.array([1]), np.array([1.0]), gt, np.array([1, 2]), np.zeros(4, bool))
    assert np.allclose(ap.per_class(), [0.0, 0.0]) and ap.map() == 0.0
