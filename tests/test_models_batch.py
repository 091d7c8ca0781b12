"""Packed tree and delta batches: layout invariants and exact round trips."""
import numpy as np
import pytest
import torch

from models_fixtures import one_thread, random_pairs, random_shape  # noqa: F401
from structedit.batch import DeltaBatch, TreeBatch
from structedit.delta import DELETE, KEEP, ShapeDelta
from structedit.shape import shapes_equal
from structedit.taxonomy import load_taxonomy


def test_tree_batch_round_trip_is_exact():
    shapes = [random_shape(i) for i in range(8)]
    for k, part in enumerate(shapes[0].parts()):
        part.id = 100 + k  # node ids survive too
    batch = TreeBatch.from_shapes(shapes)
    back = batch.to_shapes(load_taxonomy("synthetic"))
    assert [s.name for s in back] == [s.name for s in shapes]
    for a, b in zip(shapes, back):
        assert shapes_equal(a.root, b.root, atol=1e-6)
        assert [p.label for p in a.parts()] == [p.label for p in b.parts()]  # same sibling order
        assert [p.id for p in a.parts()] == [p.id for p in b.parts()]


def test_tree_batch_layout():
    shapes = [random_shape(i) for i in range(5)]
    b = TreeBatch.from_shapes(shapes)
    sizes = [s.num_nodes() for s in shapes]
    assert b.ptr.tolist() == list(np.cumsum([0] + sizes))
    assert b.boxes.shape == (sum(sizes), 10) and b.boxes.dtype == torch.float32
    assert (b.parent[b.roots] == b.roots).all()
    non_root = b.depth > 0
    assert (b.depth[non_root] == b.depth[b.parent[non_root]] + 1).all()
    assert (b.batch[non_root] == b.batch[b.parent[non_root]]).all()
    assert torch.equal(torch.bincount(b.parent[non_root], minlength=b.num_nodes), b.num_children)
    for d, idx in enumerate(b.levels):
        assert (b.depth[idx] == d).all() and (idx[1:] > idx[:-1]).all()
        if d:  # grouped by parent, parents in the order of the level above
            parents = torch.unique_consecutive(b.parent[idx])
            assert torch.equal(parents, b.levels[d - 1][b.num_children[b.levels[d - 1]] > 0])
    tax = shapes[0].taxonomy
    for (path, part), i in zip(shapes[1].walk(), range(b.ptr[1], b.ptr[2])):
        assert tax.paths[b.sem[i]] == path
        assert np.allclose(b.boxes[i].numpy(), part.box, atol=1e-6)


def test_delta_batch_round_trip():
    pairs = random_pairs(6, seed=3)
    sources = [s for s, _ in pairs]
    deltas = [d for _, d in pairs]
    assert sum(len(d.added) for d in deltas) > 0 and any((d.types == DELETE).any() for d in deltas)
    batch = DeltaBatch.from_deltas(sources, deltas)
    assert batch.added.num_trees == len(batch.added_parent) == sum(len(d.added) for d in deltas)
    assert (batch.added_parent[1:] >= batch.added_parent[:-1]).all()
    back = batch.to_deltas(TreeBatch.from_shapes(sources), load_taxonomy("synthetic"))
    for d, e in zip(deltas, back):
        assert np.array_equal(d.types, e.types)
        assert np.allclose(d.box_deltas, e.box_deltas, atol=1e-6)
        assert [i for i, _ in d.added] == [i for i, _ in e.added]
        assert all(shapes_equal(p, q, atol=1e-6) for (_, p), (_, q) in zip(d.added, e.added))


def test_delta_batch_alive_and_bad_deltas():
    source = random_shape(0)
    n = source.num_nodes()
    types = np.full(n, KEEP)
    types[1] = DELETE  # the first child of the root, with its subtree
    delta = ShapeDelta(types, np.tile([0, 0, 0, 0, 0, 0, 1.0, 0, 0, 0], (n, 1)), [])
    batch = DeltaBatch.from_deltas([source], [delta])
    first = source.root.children[0]
    assert batch.alive.sum() == n - first.num_nodes()
    bad = ShapeDelta(types, delta.box_deltas, [(1, first.copy())])
    with pytest.raises(ValueError, match="deleted"):
        DeltaBatch.from_deltas([source], [bad])
    with pytest.raises(ValueError, match="nodes"):
        DeltaBatch.from_deltas([source], [ShapeDelta(types[:-1], delta.box_deltas[:-1], [])])
