"""The furniture recogniser: degenerate clouds, a one-class distance fitted on features, its file."""
import numpy as np
import pytest
import torch

from segmentation.recogniser import (COMPONENTS, FurnitureRecogniser, NotFurnitureError, check_furniture,
                                     degenerate_reason)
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


def test_fitted_on_training_features_it_accepts_their_kind_and_refuses_others(tmp_path):
    features = training_features()
    model = FurnitureRecogniser.fit(features, "abc")
    assert model.axes.shape == (48, COMPONENTS)
    scores = model.score(features)
    assert np.median(scores) == pytest.approx(1.0, abs=0.15)  # each distance divided by its training mean
    assert (scores <= model.threshold).mean() >= 0.99
    fresh = training_features(50, seed=0)[:50] + 0.01  # the same distribution
    assert all(model.recognises(f) for f in fresh)
    far = np.random.default_rng(1).normal(size=48) * 5
    assert not model.recognises(far)
    with pytest.raises(NotFurnitureError, match="not recognised as furniture"):
        model.check(far, "x.ply")
    model.check(features[0], "x.ply")
    model.save(tmp_path / "r.pt")
    data = torch.load(tmp_path / "r.pt", weights_only=True)  # plain tensors and numbers, no code
    assert data["model_class"] == "FurnitureRecogniser" and data["config"]["segmenter_sha256"] == "abc"
    back = FurnitureRecogniser.from_pretrained(tmp_path / "r.pt")
    np.testing.assert_allclose(back.score(features[:5]), scores[:5], rtol=1e-4)
    assert back.threshold == pytest.approx(model.threshold)


@pytest.mark.slow
def test_the_bundled_recogniser_belongs_to_the_bundled_segmenter():
    from segmentation.recogniser import recogniser_for

    assert recogniser_for(None) is not None
