"""The StructureNet box VAE/AE: batched loss against the node-by-node reference, decoding."""
import numpy as np
import pytest
import torch

from models_fixtures import one_thread, random_shape  # noqa: F401
from structedit import StructureNet, StructureNetConfig
from structedit.shape import MAX_CHILDREN


def tiny(variational=True):
    torch.manual_seed(0)
    return StructureNet(StructureNetConfig(feature_size=16, hidden_size=16, variational=variational))


@pytest.mark.parametrize("variational", [True, False])
def test_batched_loss_equals_node_by_node_reference(variational):
    model = tiny(variational).eval()
    shapes = [random_shape(i) for i in range(6)]
    fast = model.loss(model.collate(shapes))
    slow = model.loss_reference(shapes)
    assert fast.keys() == slow.keys()
    assert ("kl" in fast) == variational
    for key in fast:
        assert torch.allclose(fast[key], slow[key], rtol=1e-4, atol=1e-5), key


def test_loss_decreases_and_total_is_weighted_sum():
    model = tiny().train()
    batch = model.collate([random_shape(i) for i in range(4)])
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-2)
    losses = []
    for _ in range(10):
        terms = model.loss(batch)
        optimizer.zero_grad()
        terms["total"].backward()
        optimizer.step()
        losses.append(terms["total"].item())
    assert losses[-1] < 0.5 * losses[0]
    c = model.config
    expected = (c.box_weight * terms["box"] + c.leaf_weight * terms["leaf"] + c.exists_weight * terms["exists"]
                + c.semantic_weight * terms["semantic"] + c.kl_weight * terms["kl"])
    assert torch.allclose(terms["total"], expected)


def test_encode_decode_reconstruct():
    model = tiny().eval()
    shapes = [random_shape(i) for i in range(3)]
    z = model.encode(shapes)
    assert z.shape == (3, 16) and torch.allclose(z, model.encode(shapes))
    decoded = model.decode(torch.randn(8, 16))
    decoded += model.reconstruct(shapes)
    assert len(decoded) == 11
    for s in decoded:
        s.validate()
        assert s.root.label == "chair"
        assert all(len(p.children) <= MAX_CHILDREN for p in s.parts())
        assert all(np.isfinite(p.box).all() for p in s.parts())
        assert [p.id for p in s.parts()] == list(range(s.num_nodes()))  # pre-order ids, as a file's shape has
    assert model.decode(torch.zeros(0, 16)) == []
