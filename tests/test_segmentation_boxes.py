"""Oriented boxes of point sets: enclosing, tight, centred at the extent middle, right-handed."""
import math

import numpy as np
import pytest

from segmentation.boxes import fit_obb
from structedit.quaternion import quat_to_matrix


def local_coords(points, box):
    return (points - box[:3]) @ quat_to_matrix(box[6:10])


def skewed_box_points(rng, yaw=0.4, size=(0.6, 0.2, 0.3), n=2000):
    """Points on a yawed box's surface, 90% of them crowded near one end (mean far from centre)."""
    local = rng.uniform(-0.5, 0.5, size=(n, 3))
    local[: int(0.9 * n), 0] = rng.uniform(0.3, 0.5, int(0.9 * n))
    axis = rng.integers(0, 3, n)
    local[np.arange(n), axis] = np.sign(local[np.arange(n), axis]) * 0.5
    local[:4] = [[-0.5, -0.5, -0.5], [0.5, 0.5, 0.5], [-0.5, 0.5, -0.5], [0.5, -0.5, 0.5]]  # the extremes
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])
    return (local * size) @ rot.T + [0.3, -0.1, 0.2], np.array(size)


@pytest.mark.parametrize("upright", [True, False])
def test_box_encloses_skewed_points_tightly_centred_at_extent_middle(upright):
    pts, size = skewed_box_points(np.random.default_rng(0))
    box = fit_obb(pts, upright=upright)
    local = local_coords(pts, box)
    half = box[3:6] / 2
    assert (np.abs(local) <= half + 1e-9).all()  # encloses
    assert np.allclose(local.max(0), half, atol=1e-9) and np.allclose(local.min(0), -half, atol=1e-9)  # tight, centred
    assert np.isclose(np.linalg.det(quat_to_matrix(box[6:10])), 1.0)  # right-handed
    assert np.linalg.norm(pts.mean(0) - box[:3]) > 0.1  # not the point mean
    if upright:  # the exact box: the point set's own
        assert np.allclose(box[:3], [0.3, -0.1, 0.2], atol=1e-6)
        assert np.allclose(np.sort(box[3:6]), np.sort(size), atol=1e-6)


def test_upright_box_keeps_y_up_and_folds_yaw():
    pts, _ = skewed_box_points(np.random.default_rng(1), yaw=0.4 + math.pi / 2)
    box = fit_obb(pts, upright=True)
    m = quat_to_matrix(box[6:10])
    assert np.allclose(m[:, 1], [0, 1, 0])
    yaw = math.atan2(-m[2, 0], m[0, 0])
    assert -math.pi / 4 <= yaw < math.pi / 4


def test_axis_aligned_points_get_identity_rotation():
    rng = np.random.default_rng(2)
    pts = rng.uniform([-0.3, 0, -0.2], [0.3, 0.1, 0.2], size=(500, 3))
    pts[:8] = np.array(np.meshgrid([-0.3, 0.3], [0, 0.1], [-0.2, 0.2])).reshape(3, -1).T  # the corners
    box = fit_obb(pts, upright=True)
    assert np.allclose(box[6:10], [1, 0, 0, 0], atol=1e-9)
    assert np.allclose(box[:3], (pts.min(0) + pts.max(0)) / 2)


def test_square_footprint_is_tight_where_pca_is_ambiguous():
    rng = np.random.default_rng(3)
    c, s = math.cos(0.3), math.sin(0.3)
    local = rng.uniform(-0.5, 0.5, size=(3000, 3)) * [0.5, 0.05, 0.5]
    pts = local @ np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]]).T
    box = fit_obb(pts, upright=True)
    assert np.prod(box[3:6]) < 1.02 * 0.5 * 0.05 * 0.5


def test_degenerate_inputs():
    assert np.allclose(fit_obb(np.array([[1.0, 2.0, 3.0]]))[:6], [1, 2, 3, 0, 0, 0])
    line = np.outer(np.linspace(0, 1, 10), [1.0, 0.0, 1.0])
    box = fit_obb(line)
    assert np.allclose(np.sort(box[3:6]), [0, 0, math.sqrt(2)], atol=1e-9)
    with pytest.raises(ValueError):
        fit_obb(np.zeros((0, 3)))
