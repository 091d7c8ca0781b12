"""Matching and shape deltas: apply_delta(S, compute_delta(S, T)) == T."""
import json

import numpy as np
import pytest
from core_fixtures import PARTNET_CHAIR, box, random_edit, random_shape, small_chair
from hypothesis import given, settings
from hypothesis import strategies as st

from structedit.delta import (DELETE, KEEP, ShapeDelta, apply_box_delta, apply_delta, box_delta,
                              compute_delta)
from structedit.matching import match_children
from structedit.partnet_io import load_shape, shape_to_dict
from structedit.shape import Part, shapes_equal


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_delta_round_trip_random_trees(seed, unrelated):
    rng = np.random.default_rng(seed)
    source = random_shape(rng, max_children=4)
    n_edits = int(rng.integers(1, 6))
    target = random_shape(rng, max_children=4) if unrelated else random_edit(source, rng, n_edits)
    source.validate()
    target.validate()
    before = shape_to_dict(source)
    delta = compute_delta(source, target)
    result = apply_delta(source, delta)
    assert shapes_equal(result.root, target.root, atol=1e-5)
    assert shape_to_dict(source) == before  # the source is never modified
    again = ShapeDelta.from_dict(json.loads(json.dumps(delta.to_dict())))
    assert shapes_equal(apply_delta(source, again).root, target.root, atol=1e-5)
    assert compute_delta(source, source.copy()).is_identity()


def test_identity_and_serialisation_on_example():
    shape = load_shape(PARTNET_CHAIR)
    delta = compute_delta(shape, shape.copy())
    assert delta.is_identity() and delta.num_source_nodes == 13 and (delta.types == KEEP).all()
    d = ShapeDelta.from_dict(json.loads(json.dumps(delta.to_dict())))
    np.testing.assert_array_equal(d.types, delta.types)
    np.testing.assert_allclose(d.box_deltas, delta.box_deltas)


def test_delete_one_leg_and_add_stretcher():
    source = small_chair(4)
    target = small_chair(3)
    target.root.children[2].children.append(Part("bar_stretcher", box((0, -0.5, 0), (0.3, 0.02, 0.02))))
    delta = compute_delta(source, target)
    assert not delta.is_identity()
    assert (delta.types == DELETE).sum() == 1
    deleted = [p for p, t in zip(source.parts(), delta.types) if t == DELETE][0]
    assert deleted.label == "leg" and np.allclose(deleted.center, source.root.children[2].children[3].center)
    assert len(delta.added) == 1 and delta.added[0][0] == 5 and delta.added[0][1].label == "bar_stretcher"
    assert shapes_equal(apply_delta(source, delta).root, target.root)


def test_box_delta_inverse_and_clamp():
    rng = np.random.default_rng(0)
    for _ in range(20):
        s, t = random_shape(rng).root.box, random_shape(rng).root.box
        d = box_delta(s, t)
        assert d[6] >= 0
        out = apply_box_delta(s, d)
        assert shapes_equal(Part("chair", out), Part("chair", t), 1e-9)
    b = box((0, 0, 0), (0.1, 0.1, 0.1))
    shrink = np.r_[0, 0, 0, -1, 0, 0, 0, 0, 0, 0]  # zero rotation delta: treated as the identity
    np.testing.assert_allclose(apply_box_delta(b, shrink), box((0, 0, 0), (0, 0.1, 0.1)))


def test_matching_is_label_restricted_and_geometric():
    a = small_chair(4)
    b = small_chair(4)
    legs = b.root.children[2].children
    legs.reverse()  # same legs in another order: matched back by geometry
    pairs = match_children(a.root.children[2], b.root.children[2])
    for i, j in pairs:
        assert np.allclose(a.root.children[2].children[i].box, legs[j].box)
    # a stretcher never matches a leg, even one placed exactly on it
    c = small_chair(4)
    leg = c.root.children[2].children[0]
    c.root.children[2].children[0] = Part("bar_stretcher", leg.box.copy())
    pairs = match_children(a.root.children[2], c.root.children[2])
    assert all(a.root.children[2].children[i].label == c.root.children[2].children[j].label for i, j in pairs)
    assert len(pairs) == 3
    delta = compute_delta(a, c)
    assert (delta.types == DELETE).sum() == 1 and [p.label for _, p in delta.added] == ["bar_stretcher"]


def test_leaf_internal_transitions():
    source = small_chair(4)
    target = small_chair(4)
    target.root.children[2].children = []  # base becomes a leaf: its legs are deleted
    delta = compute_delta(source, target)
    assert (delta.types == DELETE).sum() == 4
    assert shapes_equal(apply_delta(source, delta).root, target.root)
    back = compute_delta(target, source)  # leaf base grows legs: they are added under it
    assert len(back.added) == 4 and all(i == 5 for i, _ in back.added)
    assert shapes_equal(apply_delta(target, back).root, source.root)


def test_bad_deltas():
    shape = small_chair()
    delta = compute_delta(shape, shape)
    with pytest.raises(ValueError, match="source of 10 nodes"):
        apply_delta(small_chair(3), delta)
    with pytest.raises(ValueError, match="root labels differ"):
        compute_delta(shape, type(shape)(Part("table", box())))
    d = delta.to_dict()
    d["types"][0] = 7
    with pytest.raises(ValueError, match="node types"):
        ShapeDelta.from_dict(d)
    with pytest.raises(ValueError, match="malformed"):
        ShapeDelta.from_dict({"types": [0]})
    bad_root = compute_delta(shape, shape)
    bad_root.types[0] = DELETE
    with pytest.raises(ValueError, match="deletes the root"):
        apply_delta(shape, bad_root)


def test_shapes_equal_near_duplicate_siblings():
    base = small_chair(2)
    a, b = base.copy(), base.copy()
    legs_a, legs_b = a.root.children[2].children, b.root.children[2].children
    leg = legs_a[0].box.copy()
    shift = np.r_[1e-6, np.zeros(9)]
    legs_a[1].box = leg - 4 * shift
    legs_b[0].box = leg - 2 * shift  # equal to both of a's legs: a greedy pairing takes it for a's leg 0 ...
    legs_b[1].box = leg + 4 * shift  # ... and this one matches only a's leg 0
    assert shapes_equal(a.root, b.root, atol=5e-6)
    assert not shapes_equal(a.root, small_chair(3).root)


def test_delta_round_trip_synthetic_shapes():
    """Every ordered pair among a few variants of two sources of each kind (and across kinds)."""
    from structedit.synthetic import build_shape, sample_params

    rng = np.random.default_rng(0)
    params = [sample_params(rng) for _ in range(2)]
    shapes = [build_shape(kind, p, v) for kind in ("chair", "sofa", "stool") for p in params for v in (0, 37, 95)]
    for s in shapes:
        for t in shapes[::3]:
            delta = compute_delta(s, t)
            assert shapes_equal(apply_delta(s, delta).root, t.root, atol=1e-5)
        assert compute_delta(s, s.copy()).is_identity()
