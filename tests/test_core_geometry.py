"""Quaternions, 12-d <-> 10-d boxes, surface sampling, Chamfer and the box distance."""
import itertools

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from structedit.box import (BoxError, aligned_box, axis_renaming, box10_to_box12, box12_to_box10, box_points,
                            box_surface_area, sample_box_surfaces)
from structedit.chamfer import box_distance, box_distance_matrix, chamfer
from structedit.quaternion import matrix_to_quat, quat_canonical, quat_conj, quat_mul, quat_rotate, quat_to_matrix

quats = st.lists(st.floats(-1, 1, allow_nan=False), min_size=4, max_size=4).filter(
    lambda v: np.linalg.norm(v) > 0.1).map(lambda v: np.asarray(v) / np.linalg.norm(v))


@settings(max_examples=100, deadline=None)
@given(quats)
def test_matrix_quat_round_trip_with_sign(q):
    m = quat_to_matrix(q)
    np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(m) == pytest.approx(1)
    back = matrix_to_quat(m)
    np.testing.assert_array_equal(quat_canonical(back), back)
    assert back[0] >= 0
    if abs(q[0]) > 1e-9:  # otherwise the sign is set by rounding noise: compare up to sign
        np.testing.assert_allclose(back, quat_canonical(q), atol=1e-9)
    else:
        assert min(np.abs(back - q).max(), np.abs(back + q).max()) < 1e-9


@settings(max_examples=100, deadline=None)
@given(quats, st.lists(st.floats(-2, 2), min_size=3, max_size=3), st.lists(st.floats(0, 3), min_size=3, max_size=3))
def test_box12_round_trip_any_right_handed_frame(q, center, size):
    m = quat_to_matrix(q)
    b12 = np.concatenate([center, size, m[:, 0], m[:, 1]])
    b10 = box12_to_box10(b12)
    assert b10[6] >= 0
    np.testing.assert_allclose(box10_to_box12(b10), b12, atol=1e-9)
    np.testing.assert_allclose(quat_to_matrix(b10[6:])[:, 2], np.cross(m[:, 0], m[:, 1]), atol=1e-9)  # z = x cross y
    np.testing.assert_allclose(box10_to_box12(np.concatenate([b10[:6], -b10[6:]])), b12, atol=1e-9)  # -q: same box


def test_box12_rejects():
    good = np.array([0, 0, 0, 1, 1, 1, 1, 0, 0, 0, 1, 0], dtype=float)
    for bad, msg in [(np.r_[good[:3], -1, good[4:]], "negative size"), (np.r_[np.nan, good[1:]], "NaN"),
                     (np.r_[good[:6], 1, 0, 0, 1, 0.2, 0], "far from orthonormal"), (good[:11], "12 numbers")]:
        with pytest.raises(BoxError, match=msg):
            box12_to_box10(bad)


def test_quaternion_ops_numpy_and_torch():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(5, 4)), rng.normal(size=(5, 4))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    np.testing.assert_allclose(quat_to_matrix(quat_mul(a, b)), quat_to_matrix(a) @ quat_to_matrix(b), atol=1e-12)
    np.testing.assert_allclose(quat_mul(a, quat_conj(a)), np.tile([1, 0, 0, 0], (5, 1)), atol=1e-12)
    v = rng.normal(size=(5, 3))
    np.testing.assert_allclose(quat_rotate(a, v), np.einsum("nij,nj->ni", quat_to_matrix(a), v), atol=1e-12)
    ta, tb = torch.as_tensor(a), torch.as_tensor(b)
    np.testing.assert_allclose(quat_mul(ta, tb).numpy(), quat_mul(a, b), atol=1e-12)
    np.testing.assert_allclose(quat_rotate(ta, torch.as_tensor(v)).numpy(), quat_rotate(a, v), atol=1e-12)
    np.testing.assert_allclose(quat_canonical(-ta).numpy(), quat_canonical(a), atol=1e-12)
    half_turns = np.array([[0, 0, 0, -1.0], [0, -0.6, 0.8, 0], [-0.0, 0.0, 0, 1]])
    for form in (half_turns, torch.as_tensor(half_turns)):
        np.testing.assert_array_equal(np.asarray(quat_canonical(form)), [[0, 0, 0, 1], [0, 0.6, -0.8, 0], [0, 0, 0, 1]])
    # a 90 degree turn about y maps x to -z
    q = np.array([np.cos(np.pi / 4), 0, np.sin(np.pi / 4), 0])
    np.testing.assert_allclose(quat_rotate(q, np.array([1.0, 0, 0])), [0, 0, -1], atol=1e-12)


def _boxes():
    rng = np.random.default_rng(1)
    q = rng.normal(size=(3, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.concatenate([rng.uniform(-1, 1, (3, 3)), np.array([[1, 0.5, 0.2], [0.1, 0.1, 0.1], [2, 1, 1.0]]), q], 1)


def test_sampling_area_weighted_on_surface_deterministic():
    boxes = _boxes()
    pts, idx = sample_box_surfaces(boxes, 20000, seed=3)
    pts2, idx2 = sample_box_surfaces(boxes, 20000, seed=3)
    np.testing.assert_array_equal(pts, pts2)
    np.testing.assert_array_equal(idx, idx2)
    assert not np.array_equal(pts, sample_box_surfaces(boxes, 20000, seed=4)[0])
    area = box_surface_area(boxes)
    frac = np.bincount(idx, minlength=3) / len(idx)
    np.testing.assert_allclose(frac, area / area.sum(), atol=0.015)
    # in each box's frame, every point lies on the surface: max |coord| / half-size == 1
    rot = quat_to_matrix(boxes[:, 6:])
    local = np.einsum("nji,nj->ni", rot[idx], pts - boxes[idx, :3]) / (boxes[idx, 3:6] / 2)
    np.testing.assert_allclose(np.abs(local).max(1), 1, atol=1e-9)
    assert (np.abs(local) <= 1 + 1e-9).all()
    # faces of one box are also area-weighted: the big faces of box 2 (sizes 2, 1, 1) hold 2/5 each axis
    on = idx == 2
    axis = np.abs(local[on]).argmax(1)
    np.testing.assert_allclose(np.bincount(axis, minlength=3) / on.sum(), [0.2, 0.4, 0.4], atol=0.02)


def test_box_points_weights():
    boxes = torch.as_tensor(_boxes())
    pts, w = box_points(boxes)
    assert pts.shape == (3, 150, 3) and w.shape == (3, 150)
    torch.testing.assert_close(w.sum(1), torch.ones(3, dtype=w.dtype))


def test_chamfer_forms_and_gradient():
    rng = np.random.default_rng(0)
    x = torch.tensor(rng.normal(size=(2, 30, 3)), requires_grad=True)
    y = torch.tensor(rng.normal(size=(2, 20, 3)), requires_grad=True)
    d = torch.cdist(x.detach(), y.detach())
    ref = 0.5 * (d.min(2).values.mean(1) + d.min(1).values.mean(1))
    ref2 = 0.5 * ((d ** 2).min(2).values.mean(1) + (d ** 2).min(1).values.mean(1))
    torch.testing.assert_close(chamfer(x, y), ref)
    torch.testing.assert_close(chamfer(x, y, squared=True), ref2)
    xs, ys = x[:1, :6].detach().requires_grad_(True), y[:1, :5].detach().requires_grad_(True)
    assert torch.autograd.gradcheck(lambda a, b: chamfer(a, b), (xs, ys))
    assert torch.autograd.gradcheck(lambda a, b: chamfer(a, b, squared=True), (xs, ys))
    w = torch.rand(2, 30, dtype=torch.float64)
    w = w / w.sum(1, keepdim=True)
    torch.testing.assert_close(chamfer(x, y, wx=w), 0.5 * ((d.min(2).values * w).sum(1) + d.min(1).values.mean(1)))
    # identical sets: zero, with a finite (zero) gradient
    z = x.detach().clone().requires_grad_(True)
    out = chamfer(z, x.detach())
    out.sum().backward()
    assert out.abs().max() < 1e-6 and torch.isfinite(z.grad).all() and z.grad.abs().max() < 1e-3


def test_chamfer_float32_precise_near_zero():
    x = torch.rand(1, 500, 3) + 5.0  # far from the origin
    assert chamfer(x, x.clone()).item() < 1e-4


def test_box_distance_properties():
    b = torch.as_tensor(_boxes())
    a = b.roll(1, 0)
    torch.testing.assert_close(box_distance(a, b), box_distance(b, a))
    assert box_distance(b, b).abs().max() < 1e-12
    neg = b.clone()
    neg[:, 6:] *= -1
    assert box_distance(b, neg).abs().max() < 1e-12
    assert (box_distance(a, b) > 1e-3).all()
    m = box_distance_matrix(b, a[:2])
    ref = box_distance(b.repeat_interleave(2, 0), a[:2].repeat(3, 1)).view(3, 2)
    torch.testing.assert_close(m, ref)
    assert box_distance_matrix(b[:0], a).shape == (0, 3)
    # gradient flows to centres, sizes and rotations
    p = b.clone().requires_grad_(True)
    box_distance(p, a).sum().backward()
    assert (p.grad[:, :3].abs().sum(1) > 0).all() and torch.isfinite(p.grad).all()


def test_box_distance_equivalent_parameterisation_is_zero():
    # one physical box, its axes cycled (x->y->z) together with the sizes: the face grids coincide,
    # so the box distance is 0 (the box *delta* between the two is still a 120 degree rotation)
    a = torch.tensor([[0.1, 0.2, 0.3, 0.5, 0.2, 0.1, 1, 0, 0, 0]], dtype=torch.float64)
    q = matrix_to_quat(np.stack([[0, 1, 0], [0, 0, 1], [1, 0, 0]], 1).astype(float))
    b = torch.tensor([[0.1, 0.2, 0.3, 0.2, 0.1, 0.5, *q]], dtype=torch.float64)
    assert box_distance(a, b).item() < 1e-12
    c = b.clone()
    c[0, 3:6] = torch.tensor([0.5, 0.2, 0.1])  # sizes not permuted with the axes: a different box
    assert box_distance(a, c).item() > 1e-3


def test_a_box_aligned_to_another_is_the_same_box_its_long_axis_on_the_others():
    def corners(b):
        r = quat_to_matrix(b[6:10] / np.linalg.norm(b[6:10]))
        return np.sort(np.array(list(itertools.product((-0.5, 0.5), repeat=3))) * b[3:6] @ r.T + b[:3], axis=0)

    rng = np.random.default_rng(3)
    for _ in range(50):
        box, like = (np.concatenate([rng.normal(size=3), rng.uniform(0.01, 1, 3), rng.normal(size=4)]) for _ in range(2))
        aligned = aligned_box(box, like)
        np.testing.assert_allclose(corners(aligned), corners(box), atol=1e-9)
        np.testing.assert_allclose(aligned_box(aligned, like), aligned, atol=1e-9)
        renaming = axis_renaming(box, like)
        assert np.linalg.det(renaming) == pytest.approx(1) and set(np.abs(renaming).sum(0)) == {1}
    leg = np.array([0, 0, 0, 0.06, 0.5, 0.06, 1, 0, 0, 0.0])
    lying = np.array([0, 0, 0, 0.5, 0.05, 0.07, 1, 0, 0, 0.0])  # a shorter, thinner leg named along x
    assert aligned_box(lying, leg)[3:6].argmax() == 1
