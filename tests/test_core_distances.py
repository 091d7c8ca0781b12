"""geo_distance, struct_distance and k-nearest neighbourhoods."""
import numpy as np
import pytest
import torch
from core_fixtures import PARTNET_CHAIR, box, random_edit, random_shape, small_chair
from scipy.spatial.distance import cdist

from structedit.box import sample_box_surfaces
from structedit.chamfer import chamfer
from structedit.distances import geo_distance, geo_distance_matrix, shape_points, struct_distance
from structedit.neighborhoods import Neighborhoods, knn_neighborhoods
from structedit.partnet_io import load_shape
from structedit.shape import Part, Shape


def test_geo_distance_definition():
    a, b = small_chair(4), small_chair(3)
    pa, pb = shape_points(a, 2048), shape_points(b, 2048)
    d = cdist(pa, pb)
    expected = 0.5 * (d.min(1).mean() + d.min(0).mean())  # not squared, mean of the two directions
    assert geo_distance(a, b) == pytest.approx(expected, rel=1e-12)
    assert geo_distance(a, b, n_points=2048, seed=0) == geo_distance(b, a)
    assert geo_distance(a, b, seed=1) != geo_distance(a, b, seed=0)
    assert geo_distance(a, b, seed=1) == pytest.approx(geo_distance(a, b, seed=0), rel=0.2)
    # agrees with the torch Chamfer of chamfer.py
    t = chamfer(torch.as_tensor(pa.copy())[None], torch.as_tensor(pb.copy())[None]).item()
    assert t == pytest.approx(expected, rel=1e-6)


def test_the_distance_matrix_holds_every_pairs_geo_distance():
    refs = [small_chair(4), small_chair(3)]
    outs = [small_chair(2), refs[0].copy(), small_chair(3), small_chair(1)]  # a copy: its second draw
    matrix = geo_distance_matrix(refs, outs)
    expected = [[geo_distance(r, o) for o in outs] for r in refs]
    np.testing.assert_allclose(matrix, expected, rtol=1e-12)
    assert matrix[0, 1] > 0 and geo_distance_matrix(refs, []).shape == (2, 0)


def _floor(shape: Shape, n_points: int = 2048, draws: int = 8) -> np.ndarray:
    """Chamfer distances between independent samples of one shape: the sampling noise floor."""
    boxes = shape.leaf_boxes()
    pts = [sample_box_surfaces(boxes, n_points, 100 + i)[0] for i in range(draws)]
    return np.array([0.5 * (cdist(p, q).min(1).mean() + cdist(p, q).min(0).mean())
                     for p, q in zip(pts[::2], pts[1::2])])


def test_each_shape_is_sampled_independently():
    a = small_chair(4)
    floor = _floor(a)
    # a shape against itself: the noise floor of two independent samples, as the paper's protocol
    self_distance = geo_distance(a, a.copy())
    assert floor.min() * 0.7 < self_distance < floor.max() * 1.3
    # the samples of a shape do not depend on the other shape: one point set per shape
    b, c = small_chair(3), small_chair(2)
    geo_distance(a, b)
    before = shape_points(a).copy()
    geo_distance(a, c)
    np.testing.assert_array_equal(shape_points(a), before)
    # an output that keeps the source's parts but for one: its unchanged parts are sampled afresh,
    # so the distance cannot fall below the noise floor (a shared seed would give far less)
    moved = a.copy()
    moved.root.children[2].children[0].box[0] += 0.001
    assert geo_distance(a, moved) > 0.7 * floor.min()
    shared = sample_box_surfaces(moved.leaf_boxes(), 2048, 0)[0], sample_box_surfaces(a.leaf_boxes(), 2048, 0)[0]
    assert 0.5 * (cdist(*shared).min(1).mean() + cdist(*shared).min(0).mean()) < 0.2 * floor.min()


@pytest.mark.parametrize("seed", [0, 1])
def test_geo_distance_does_not_depend_on_child_order(seed):
    rng = np.random.default_rng(seed)
    a = random_shape(rng, 4)
    b = random_edit(a, rng, 3)
    permuted = a.copy()
    for part in permuted.parts():
        part.children = [part.children[i] for i in rng.permutation(len(part.children))]
    assert [p.label for p in permuted.leaves()] != [p.label for p in a.leaves()] or len(a.leaves()) < 3
    # the same point set, so not only within the sampling noise but exactly
    assert geo_distance(permuted, b, seed=seed) == pytest.approx(geo_distance(a, b, seed=seed), rel=1e-12)
    assert geo_distance(a, permuted) == pytest.approx(geo_distance(a, a.copy()), rel=1e-12)


def test_geo_distance_only_leaves_and_translation():
    a = small_chair(4)
    b = a.copy()
    b.root.box[3:6] *= 3  # internal boxes do not count
    b.root.children[2].box[:3] += 1
    assert geo_distance(a, b) == geo_distance(a, a.copy())
    c = a.copy()
    for p in c.parts():
        p.box[0] += 0.5  # all leaves moved by 0.5 along x
    assert 0.2 < geo_distance(a, c) < 0.5


def test_shape_points_deterministic_and_cached():
    a = small_chair()
    p = shape_points(a, 512, 3)
    assert p.shape == (512, 3) and not p.flags.writeable
    swapped = a.copy()
    swapped.root.children.reverse()
    np.testing.assert_array_equal(shape_points(swapped, 512, 3), p)
    assert not np.array_equal(shape_points(a, 512, 4), p)
    b = a.copy()
    b.root.children[1].box[0] += 0.1  # a changed shape gets new points, not stale cache entries
    assert not np.array_equal(shape_points(b, 512, 3), p)


def test_struct_distance_hand_cases():
    example = load_shape(PARTNET_CHAIR)
    assert struct_distance(example, example.copy()) == 0.0
    fewer = example.copy()
    del fewer.root.children[2].children[0].children[1]  # one leg less
    assert struct_distance(example, fewer) == pytest.approx(1 / 13)
    assert struct_distance(fewer, example) == pytest.approx(1 / 12)
    moved = example.copy()
    moved.root.children[0].box[:3] += 0.3  # geometry alone changes nothing structural
    assert struct_distance(example, moved) == 0.0
    # leaf vs internal: the chair base's subtree (regular_leg_base + 4 legs) is unmatched
    bare = example.copy()
    bare.root.children[2].children = []
    assert struct_distance(example, bare) == pytest.approx(5 / 13)
    # 2 legs vs 4 legs plus a stretcher: 2 legs + 1 stretcher unmatched, over 8 nodes of a
    a, b = small_chair(2), small_chair(4)
    b.root.children[2].children.append(Part("bar_stretcher", box((0, -0.5, 0), (0.3, 0.02, 0.02))))
    assert struct_distance(a, b) == pytest.approx(3 / 8)
    other_root = type(a)(Part("table", box()))
    assert struct_distance(other_root, a) == pytest.approx((1 + 8) / 1)


def _brute(shapes, dist, k):
    m = np.array([[dist(i, j) if i != j else np.inf for j in range(len(shapes))] for i in range(len(shapes))])
    order = np.array([np.lexsort((np.arange(len(row)), row))[:k] for row in m])
    return order, np.take_along_axis(m, order, 1)


@pytest.fixture(scope="module")
def tiny_set():
    rng = np.random.default_rng(5)
    base = [random_shape(rng, 3) for _ in range(3)]
    shapes = [random_edit(b, rng, 2) for b in base for _ in range(3)]
    return shapes + [shapes[0].copy()]  # a duplicate: distance 0, tie handling


def test_knn_geo_matches_brute_force(tiny_set, tmp_path):
    k = 3
    idx, dist = _brute(tiny_set, lambda i, j: geo_distance(tiny_set[i], tiny_set[j], 256), k)
    for batch_size in (4, 100):
        nb = knn_neighborhoods(tiny_set, k, "geo", batch_size=batch_size, progress=False, n_points=256)
        np.testing.assert_array_equal(nb.indices, idx)
        np.testing.assert_allclose(nb.distances, dist, rtol=1e-12)
        assert nb.radius == pytest.approx(dist.mean()) and nb.metric == "geo" and nb.k == k
    assert (nb.indices != np.arange(len(tiny_set))[:, None]).all()  # the source itself is excluded
    # the duplicate is the nearest, at the noise floor of two independent samples (not 0)
    assert nb.indices[0, 0] == len(tiny_set) - 1 and 0 < nb.distances[0, 0] < nb.distances[0, 1]
    torch_nb = knn_neighborhoods(tiny_set, k, "geo", batch_size=4, progress=False, n_points=256, backend="torch")
    np.testing.assert_allclose(torch_nb.distances, dist, atol=1e-4)  # float32
    nb.save(tmp_path / "n.npz")
    back = Neighborhoods.load(tmp_path / "n.npz")
    np.testing.assert_array_equal(back.indices, nb.indices)
    np.testing.assert_array_equal(back.distances, nb.distances)
    assert (back.radius, back.metric, back.k) == (nb.radius, "geo", k)


def test_knn_struct_matches_brute_force(tiny_set):
    k = 4
    # the distance of source s to neighbour t is normalised by the neighbour's nodes
    idx, dist = _brute(tiny_set, lambda i, j: struct_distance(tiny_set[j], tiny_set[i]), k)
    for workers in (1, 2):
        nb = knn_neighborhoods(tiny_set, k, "struct", progress=False, workers=workers)
        np.testing.assert_array_equal(nb.indices, idx)
        np.testing.assert_allclose(nb.distances, dist)
        assert nb.radius == pytest.approx(dist.mean())


def test_knn_errors(tiny_set, tmp_path):
    with pytest.raises(ValueError, match="k must be"):
        knn_neighborhoods(tiny_set, len(tiny_set), progress=False)
    with pytest.raises(ValueError, match="unknown metric"):
        knn_neighborhoods(tiny_set, 2, "cosine", progress=False)
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a neighbourhood file"):
        Neighborhoods.load(tmp_path / "bad.npz")
