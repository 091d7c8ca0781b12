"""The furniture recogniser: degenerate clouds, a one-class distance fitted on features, its file."""
import numpy as np
import pytest
import torch

from segmentation.orientation import yaw_matrix
from segmentation.recogniser import (COMPONENTS, FurnitureRecogniser, NotFurnitureError, OneClassModel,
                                     check_furniture, degenerate_reason, shape_descriptor)
from structedit.errors import InputError


def training_features(n=200, dim=48, seed=0):
    rng = np.random.default_rng(seed)
    basis = rng.normal(size=(8, dim))
    return rng.normal(size=(n, 8)) @ basis + 0.05 * rng.normal(size=(n, dim)) + 3.0


def test_degenerate_clouds():
    rng = np.random.default_rng(0)
    assert degenerate_reason(rng.normal(size=(500, 3))) is None
    assert "one spot" in degenerate_reason(np.full((300, 3), 2.5))
    assert "distinct" in degenerate_reason(np.repeat(rng.normal(size=(5, 3)), 60, axis=0))
    assert "line" in degenerate_reason(np.outer(rng.normal(size=500), [1, 2, 0.5]) + 1e-6 * rng.normal(size=(500, 3)))
    assert "plane" in degenerate_reason(np.c_[rng.normal(size=(500, 2)), np.zeros(500)] @ np.linalg.qr(rng.normal(size=(3, 3)))[0])
    with pytest.raises(NotFurnitureError, match="--force") as e:
        check_furniture(np.zeros((400, 3)), "c.ply")
    assert isinstance(e.value, InputError) and str(e.value).startswith("c.ply: ")


def test_a_one_class_model_accepts_its_training_kind_and_refuses_others():
    features = training_features()
    model = OneClassModel.fit(features)
    assert model.axes.shape == (48, COMPONENTS)
    scores = model.score(features)
    assert np.median(scores) == pytest.approx(1.0, abs=0.15)  # each distance divided by its training mean
    assert (scores <= model.threshold).mean() >= 0.99
    fresh = training_features(50, seed=0) + 0.01  # the same distribution
    assert (model.score(fresh) <= model.threshold).all()
    assert model.score(np.random.default_rng(1).normal(size=48) * 5)[0] > model.threshold


def box_surface(n, size, rng):
    points = rng.uniform(-0.5, 0.5, (n, 3))
    face = rng.integers(0, 3, n)
    points[np.arange(n), face] = np.sign(points[np.arange(n), face]) * 0.5
    return points * size


def chair_like(rng, n=3000):
    seat = box_surface(n // 3, (1, 0.1, 1), rng) + [0, 0.5, 0]
    back = box_surface(n // 3, (1, 1, 0.1), rng) + [0, 1.0, -0.45]
    legs = np.concatenate([box_surface(n // 12, (0.08, 0.5, 0.08), rng) + [x, 0.25, z]
                           for x in (-0.45, 0.45) for z in (-0.45, 0.45)])
    return np.concatenate([seat, back, legs])


def test_the_shape_descriptor_ignores_yaw_and_tells_a_chair_from_a_box(tmp_path):
    rng = np.random.default_rng(0)
    chair = chair_like(rng)
    a = shape_descriptor(chair)
    b = shape_descriptor(chair @ yaw_matrix(1.1).T * 3 + [5, 1, -2])
    np.testing.assert_allclose(a, b, atol=0.05)  # up to the cells points fall into at their borders
    chairs = np.stack([shape_descriptor(chair_like(np.random.default_rng(s)) * rng.uniform(0.8, 1.2, 3))
                       for s in range(60)])
    features = training_features(60)
    model = FurnitureRecogniser(OneClassModel.fit(features), OneClassModel.fit(chairs, std_floor=0.05), "abc")
    cube = box_surface(3000, (1, 1, 1), rng)
    assert model.recognises(features[0], chair)
    assert model.scores(features[0], cube)["geometry"] > 1
    with pytest.raises(NotFurnitureError, match="not recognised as furniture"):
        model.check(features[0], cube, "x.ply")
    model.save(tmp_path / "r.pt")
    data = torch.load(tmp_path / "r.pt", weights_only=True)  # plain tensors and numbers, no code
    assert data["model_class"] == "FurnitureRecogniser" and data["config"]["segmenter_sha256"] == "abc"
    back = FurnitureRecogniser.from_pretrained(tmp_path / "r.pt")
    assert back.scores(features[0], cube) == pytest.approx(model.scores(features[0], cube), rel=1e-4)


@pytest.mark.slow
def test_the_bundled_recogniser_belongs_to_the_bundled_segmenter():
    from segmentation.recogniser import recogniser_for

    assert recogniser_for(None) is not None


def test_a_shape_without_seat_or_legs_is_refused():
    from segmentation.recogniser import check_structure
    from structedit.shape import Part, Shape

    def shape(*labels):
        return Shape(Part("chair", np.array([0, 0, 0, 1, 1, 1, 1, 0, 0, 0.0]),
                          [Part(label, np.array([0, 0, 0, 1, 1, 1, 1, 0, 0, 0.0])) for label in labels]))

    check_structure(shape("chair_seat", "leg", "leg"))  # a stool
    check_structure(shape("chair_seat", "back_single_surface", "armrest"))  # a sofa
    with pytest.raises(NotFurnitureError, match="not a seat with legs or a back") as e:
        check_structure(shape("chair_seat"), "box.ply")
    assert str(e.value).startswith("box.ply: ")
    with pytest.raises(NotFurnitureError):
        check_structure(shape("armrest", "leg"))
