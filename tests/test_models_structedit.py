"""The StructEdit cVAE: batched loss against the node-by-node reference, training, inference API."""
import numpy as np
import pytest
import torch

from models_fixtures import one_thread, random_pairs, random_shape  # noqa: F401
from structedit import StructEdit, StructEditConfig
from structedit.delta import apply_delta, compute_delta
from structedit.distances import geo_distance
from structedit.shape import MAX_CHILDREN

TINY = dict(feature_size=16, hidden_size=16)


def tiny(variational=True, seed=0):
    torch.manual_seed(seed)
    return StructEdit(StructEditConfig(variational=variational, **TINY))


def check_shape(shape):
    shape.validate()  # labels in the taxonomy (so allowed under their parents), finite boxes, sizes >= 0
    assert all(len(p.children) <= MAX_CHILDREN for p in shape.parts())


@pytest.mark.parametrize("variational", [True, False])
def test_batched_loss_equals_node_by_node_reference(variational):
    model = tiny(variational).eval()  # eval: z = mu, so both paths see the same code
    pairs = random_pairs(5, seed=1)
    fast = model.loss(model.collate(pairs))
    slow = model.loss_reference(pairs)
    assert fast.keys() == slow.keys()
    for key in fast:
        assert torch.allclose(fast[key], slow[key], rtol=1e-4, atol=1e-5), key
    grads = torch.autograd.grad(fast["total"], list(model.parameters()), allow_unused=True)
    ref = torch.autograd.grad(slow["total"], list(model.parameters()), allow_unused=True)
    for g, r in zip(grads, ref):
        assert (g is None) == (r is None)
        if g is not None:
            assert torch.allclose(g, r, rtol=1e-3, atol=1e-5)


def test_loss_terms_and_total():
    model = tiny().train()
    terms = model.loss(model.collate(random_pairs(3)))
    assert set(terms) == {"type", "diff_box", "box", "leaf", "exists", "semantic", "kl", "total"}
    assert torch.allclose(terms["total"], model.weighted_total({k: v for k, v in terms.items() if k != "total"}))
    c = model.config
    assert (c.diff_box_weight, c.box_weight, c.type_weight, c.leaf_weight, c.exists_weight,
            c.semantic_weight, c.kl_weight) == (10, 20, 1, 1, 1, 0.1, 0.05)


def test_autoencoder_has_no_kl_term():
    model = tiny(variational=False).train()
    terms = model.loss(model.collate(random_pairs(3)))
    assert "kl" not in terms
    assert model.sampler.logvar is None


def test_root_box_delta_is_encoded_and_supervised():
    model = tiny(variational=False).eval()
    source, target = random_shape(1), random_shape(2)
    moved = target.copy()
    moved.root.box[:3] += 0.3  # only the root's box changes
    moved.root.box[3:6] *= 1.2
    a = model.collate([(source, compute_delta(source, target))])
    b = model.collate([(source, compute_delta(source, moved))])
    za, zb = model.encode_delta([source] * 2, [compute_delta(source, target), compute_delta(source, moved)])
    assert not torch.allclose(za, zb)  # the encoder sees the root's delta
    box_feat, tree_feat = model.encoder(a.source)
    z = torch.zeros(1, 16)  # the same code: only the supervision differs
    la = model._decoder_loss(a.source, a.delta, box_feat, tree_feat, z)
    lb = model._decoder_loss(b.source, b.delta, box_feat, tree_feat, z)
    assert abs(lb["diff_box"] - la["diff_box"]) > 1e-3
    for key in ("type", "box", "exists", "semantic", "leaf"):
        assert torch.isclose(la[key], lb[key]), key


@pytest.mark.slow
def test_overfits_four_pairs():
    model = tiny(variational=False)
    pairs = random_pairs(4, seed=10)
    targets = [apply_delta(s, d) for s, d in pairs]
    batch = model.collate(pairs)
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-2)
    losses = []
    for _ in range(30):
        terms = model.loss(batch)
        optimizer.zero_grad()
        terms["total"].backward()
        optimizer.step()
        losses.append(terms["total"].item())
    assert losses[-1] < 0.2 * losses[0]
    model.eval()
    sources = [s for s, _ in pairs]
    recon = model.reconstruct(sources, targets)
    for r in recon:
        check_shape(r)
    before = np.mean([geo_distance(s, t, n_points=512) for s, t in zip(sources, targets)])
    after = np.mean([geo_distance(r, t, n_points=512) for r, t in zip(recon, targets)])
    assert after < 0.9 * before


def test_generate_transfer_interpolate_give_valid_shapes():
    model = tiny().eval()
    source = random_shape(3)
    shapes = model.generate(source, n=6, seed=0)
    assert len(shapes) == 6
    for s in shapes:
        check_shape(s)
    again = model.generate(source, n=6, seed=0)
    assert [s.num_nodes() for s in again] == [s.num_nodes() for s in shapes]
    assert all(np.allclose(a.root.box, b.root.box) for a, b in zip(shapes, again))
    deltas = model.generate_deltas(source, n=6, seed=0)
    assert [apply_delta(source, d).num_nodes() for d in deltas] == [s.num_nodes() for s in shapes]
    with pytest.raises(ValueError, match="at least 1"):
        model.generate_deltas(source, n=0)
    a, b, c = random_shape(4), random_shape(5), random_shape(6)
    one = model.transfer(a, b, c)
    check_shape(one)
    many = model.transfer([a, a], [b, b], [c, source])
    assert len(many) == 2 and np.allclose(many[0].root.box, one.root.box, atol=1e-5)
    path = model.interpolate(a, compute_delta(a, b), compute_delta(a, c), steps=4)
    assert len(path) == 4
    for s in path:
        check_shape(s)


def test_encode_decode_delta_batch():
    model = tiny().eval()
    pairs = random_pairs(3, seed=4)
    sources = [s for s, _ in pairs]
    z = model.encode_delta(sources, [d for _, d in pairs])
    assert z.shape == (3, 16)
    assert torch.allclose(z, model.encode_delta(sources, [d for _, d in pairs]))  # means, no sampling
    deltas = model.decode_delta(sources, z)
    for s, d in zip(sources, deltas):
        assert d.num_source_nodes == s.num_nodes() and d.types[0] == 0
        check_shape(apply_delta(s, d))
    single = model.decode_delta(sources[1:2], z[1:2])[0]  # batching does not change a delta
    assert np.array_equal(single.types, deltas[1].types)
    assert np.allclose(single.box_deltas, deltas[1].box_deltas, atol=1e-5)
    with pytest.raises(ValueError):
        model.decode_delta(sources, z[:2])


def test_the_code_of_no_edit_decodes_to_unchanged_sizes_once_their_bias_is_taken_out():
    model = tiny().eval()
    sources = [random_shape(7), random_shape(8)]
    nothing = [compute_delta(s, s) for s in sources]
    z = model.encode_delta(sources, nothing)
    model.debias = False
    raw = model.decode_delta(sources, z)
    model.debias = True
    clean = model.decode_delta(sources, z)
    for r, c in zip(raw, clean):
        kept = c.types == 0
        assert not np.allclose(r.box_deltas[kept, 3:6], 0, atol=1e-3)  # an untrained model resizes every box
        assert np.allclose(c.box_deltas[kept, 3:6], 0, atol=1e-6)  # less its own bias: no size changes
        assert np.array_equal(c.box_deltas[:, :3], r.box_deltas[:, :3])  # centres and rotations as decoded
        assert np.array_equal(c.box_deltas[:, 6:], r.box_deltas[:, 6:])
    other = model.decode_delta(sources, torch.randn(2, 16, generator=torch.Generator().manual_seed(0)))
    twice = model.decode_delta([sources[0]] * 2, z[[0, 0]])  # one source object decoded twice: one bias
    assert np.allclose(twice[0].box_deltas, clean[0].box_deltas, atol=1e-6)
    assert not all(np.allclose(o.box_deltas, c.box_deltas, atol=1e-3) for o, c in zip(other, clean))


def test_a_shape_of_another_vocabulary_is_refused():
    """A synthetic-vocabulary chair given to a PartNet-table editor: its label ids would name table parts."""
    from structedit import StructureNet, StructureNetConfig
    from structedit.errors import InputError

    shape = random_shape(0)
    table_editor = StructEdit(StructEditConfig(taxonomy="partnet_table", **TINY))
    with pytest.raises(InputError, match="synthetic vocabulary and the model in partnet_table"):
        table_editor.generate(shape, n=1)
    with pytest.raises(InputError, match="vocabulary"):
        table_editor.transfer(shape, shape, shape)
    with pytest.raises(InputError, match="vocabulary"):
        StructureNet(StructureNetConfig(taxonomy="partnet_table", feature_size=16, hidden_size=16)).encode([shape])
    assert len(tiny().generate(shape, n=2)) == 2
