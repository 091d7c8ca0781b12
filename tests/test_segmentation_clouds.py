"""Labelled clouds: labels consistent with the shape, points on the part surfaces, randomisation."""
import math

import numpy as np
import pytest

from segmentation.clouds import (STYLES, CloudConfig, CloudTransform, leaf_classes, leaf_labels, make_cloud,
                                 normalize_points, part_sdf, sample_part_surfaces, transform_shape, uncovered)
from structedit.quaternion import quat_to_matrix
from segmentation_fixtures import chair, clean_config


def inside(points, box, tol=1e-6):
    local = (points - box[:3]) @ quat_to_matrix(box[6:10])
    return (np.abs(local) <= box[3:6] / 2 + tol).all(axis=1)


def test_leaf_classes_are_the_synthetic_leaves():
    shape = chair()
    classes = leaf_classes(shape.taxonomy)
    assert len(classes) == 10 and "chair/chair_base/leg" in classes and "chair/chair_arm" not in classes


def test_labels_match_the_leaves_and_points_lie_on_them():
    shape = chair()
    cloud = make_cloud(shape, np.random.default_rng(0), clean_config(n_points=3000))
    leaves, cls, part_idx = leaf_labels(shape)
    parts = shape.parts()
    paths = [p for p, _ in shape.walk()]
    classes = leaf_classes(shape.taxonomy)
    assert cloud.points.shape == (3000, 3) and (cloud.leaf >= 0).all()
    for k, leaf in enumerate(leaves):
        mine = cloud.leaf == k
        assert inside(cloud.points[mine], leaf.box).all()
        assert (cloud.semantic[mine] == cls[k]).all() and (cloud.part[mine] == part_idx[k]).all()
        assert parts[part_idx[k]] is leaf and classes[cls[k] - 1] == paths[part_idx[k]]
    assert len(np.unique(cloud.leaf)) == len(leaves)  # every part got points


def test_outliers_are_other_and_counts_hold():
    cfg = CloudConfig(n_points=2048, outlier_max_fraction=0.1)
    clouds = [make_cloud(chair(), np.random.default_rng(s), cfg) for s in range(5)]
    for c in clouds:
        assert len(c.points) == 2048 and np.isfinite(c.points).all()
        other = c.leaf < 0
        assert ((c.semantic == 0) == other).all() and ((c.part < 0) == other).all()
    assert sum((c.leaf < 0).sum() for c in clouds) > 0


def test_same_seed_same_cloud_other_seed_differs():
    a = make_cloud(chair(), np.random.default_rng(3))
    b = make_cloud(chair(), np.random.default_rng(3))
    c = make_cloud(chair(), np.random.default_rng(4))
    assert np.array_equal(a.points, b.points) and np.array_equal(a.leaf, b.leaf)
    assert not np.array_equal(a.points, c.points)


def test_part_balance_evens_the_point_counts_of_the_parts():
    def spread(part_balance):  # coefficient of variation of the points per leaf, over 4 clouds
        cfg = clean_config(n_points=3000, density=0.0, part_balance=part_balance)
        counts = [np.bincount(make_cloud(chair(), np.random.default_rng(s), cfg).leaf) for s in range(4)]
        return np.mean([c.std() / c.mean() for c in counts])

    assert spread(1.0) < 0.5 * spread(0.0)


@pytest.mark.parametrize("style", STYLES)
def test_shaped_surfaces_stay_inside_their_box(style):
    box = np.array([[0.1, 0.2, 0.3, 0.1, 0.6, 0.1, math.cos(0.3), 0, math.sin(0.3), 0]])
    pts, idx = sample_part_surfaces(box, np.array([STYLES.index(style)]), 2000, np.random.default_rng(0))
    assert inside(pts, box[0]).all() and (idx == 0).all()
    local = (pts - box[0, :3]) @ quat_to_matrix(box[0, 6:10])
    if style == "cylinder":  # a circle of radius 0.05 around the long (y) axis, or the caps
        r = np.hypot(local[:, 0], local[:, 2])
        side = np.abs(np.abs(local[:, 1]) - 0.3) > 1e-9
        assert np.allclose(r[side], 0.05, atol=1e-9)
    if style == "box":  # on a face
        assert np.isclose(np.abs(local) / (box[0, 3:6] / 2), 1).any(axis=1).all()


@pytest.mark.parametrize("style", STYLES)
def test_part_sdf_is_zero_on_the_surface_negative_inside_positive_outside(style):
    box = np.array([[0.1, 0.2, 0.3, 0.2, 0.6, 0.1, math.cos(0.3), 0, math.sin(0.3), 0]])
    styles, roundness = np.array([STYLES.index(style)]), np.array([0.5])
    pts, _ = sample_part_surfaces(box, styles, 500, np.random.default_rng(0), roundness)
    assert np.allclose(part_sdf(pts, box, styles, roundness), 0, atol=1e-9)
    assert part_sdf(box[:, :3], box, styles, roundness)[0, 0] == pytest.approx(-0.05)  # centre: half the thinnest side
    far = box[0, :3] + quat_to_matrix(box[0, 6:10]) @ np.array([0.0, 0.5, 0.0])  # 0.2 beyond the end along y
    assert part_sdf(far[None], box, styles, roundness)[0, 0] == pytest.approx(0.2)


def test_covered_surface_is_not_sampled():
    """A leg standing under a seat: the leg's top face and the seat's patch on it are covered."""
    seat = [0.0, 0.0, 0.0, 0.6, 0.1, 0.6, 1, 0, 0, 0]
    leg = [0.2, -0.25, 0.2, 0.1, 0.4, 0.1, 1, 0, 0, 0]  # top face at y = -0.05, the seat's bottom
    boxes, styles = np.array([seat, leg]), np.zeros(2, dtype=int)
    pts, idx = sample_part_surfaces(boxes, styles, 20000, np.random.default_rng(0))
    keep = uncovered(pts, idx, boxes, styles, np.ones(2))
    foot = np.maximum(np.abs(pts[:, 0] - 0.2), np.abs(pts[:, 2] - 0.2)) - 0.05  # < 0 over the leg's footprint
    low = np.abs(pts[:, 1] + 0.05)  # height off the seat's bottom
    patch = (foot < 0) & (low < 1e-9)
    assert patch.sum() > 20 and not keep[patch].any()  # both faces on the contact patch go
    clear = (foot > 1e-3) | (low > 1e-3)  # the rest, a rim of 1e-3 (ten tolerances) aside
    assert keep[clear].all() and keep[(idx == 1) & (pts[:, 1] > -0.06)].any()  # the leg's sides reach the seat


def test_clouds_hold_no_covered_points_unless_asked():
    shape = chair()
    boxes = np.stack([p.box for p in shape.leaves()])

    def other_sdf(cloud):  # (N,) signed distance to the nearest other leaf's solid
        sdf = part_sdf(cloud.points.astype(np.float64), boxes, cloud.styles, cloud.roundness)
        sdf[np.arange(len(sdf)), cloud.leaf] = np.inf
        return sdf.min(axis=1)

    cloud = make_cloud(shape, np.random.default_rng(2), clean_config(n_points=4000))
    assert other_sdf(cloud).min() > 1e-4 and not cloud.covered.any()
    assert len(np.unique(cloud.leaf)) == len(shape.leaves())
    before = make_cloud(shape, np.random.default_rng(2), clean_config(n_points=4000, keep_covered=True))
    assert before.covered.any() and (other_sdf(before)[before.covered] <= 1e-4).all()
    assert (other_sdf(before)[~before.covered] > 1e-4).all()


def test_transform_moves_cloud_and_shape_together():
    shape = chair()
    cfg = clean_config(yaw_max=math.pi, scale_range=(0.5, 2.0), shift_max=1.0)
    cloud = make_cloud(shape, np.random.default_rng(1), cfg)
    assert cloud.transform.yaw != 0 and cloud.transform.scale != 1
    moved = transform_shape(shape, cloud.transform)
    for k, leaf in enumerate(moved.leaves()):
        assert inside(cloud.points[cloud.leaf == k], leaf.box, tol=1e-4).all()
    assert np.allclose(CloudTransform().apply(cloud.points), cloud.points)


def test_normalize_points_unit_sphere():
    pts = np.random.default_rng(0).normal(size=(100, 3)) * 5 + 3
    norm, centre, scale = normalize_points(pts)
    assert np.isclose(np.linalg.norm(norm, axis=1).max(), 1, atol=1e-6)
    assert np.allclose(norm * scale + centre, pts, atol=1e-4)


def test_side_cut_removes_one_side_only():
    from segmentation.clouds import side_cut

    rng = np.random.default_rng(0)
    points = rng.uniform(-1, 1, (4000, 3))
    kept = side_cut(points, 0.25, np.random.default_rng(1))
    assert abs(kept.mean() - 0.75) < 0.01
    # what is cut lies beyond a vertical plane: a horizontal direction separates it from what is kept
    gone, stay = points[~kept], points[kept]
    centre = points.mean(axis=0)
    angles = np.linspace(0, 2 * np.pi, 3600, endpoint=False)
    directions = np.stack([np.cos(angles), np.zeros_like(angles), np.sin(angles)], 1)
    gap = ((gone - centre) @ directions.T).min(0) - ((stay - centre) @ directions.T).max(0)  # (3600,)
    assert gap.max() > -1e-2
    assert np.ptp(gone[:, 1]) > 1.9  # the whole height of that side goes
    np.testing.assert_array_equal(kept, side_cut(points, 0.25, np.random.default_rng(1)))
