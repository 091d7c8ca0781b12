"""The image encoder, its training loop, checkpoints and the image -> Shape model."""
import numpy as np
import pytest
import torch

from imaging.dataset import load_or_render, pick_shapes, render_set, shape_codes
from imaging.encoder import load_encoder, save_encoder
from imaging.image_to_structure import ImageToStructure
from imaging.render import render_shape
from imaging.train import TrainOptions, learning_rate, split_shapes, train_encoder, validation_loss
from imaging_fixtures import single_box_shape, tiny_chair, tiny_encoder, tiny_structurenet

SHAPES = [tiny_chair(0.2, 0.3), tiny_chair(0.8, 0.6), single_box_shape([0, 0, 0], [0.9, 0.3, 0.5]),
          single_box_shape([0, 0, 0], [0.2, 0.9, 0.2])]


def test_forward_shape_any_input_size():
    encoder = tiny_encoder(latent_dim=12).eval()
    assert encoder(torch.rand(2, 3, 32, 32)).shape == (2, 12)
    assert encoder(torch.rand(1, 3, 45, 61)).shape == (1, 12)


def test_code_statistics_undo_the_standardisation():
    encoder = tiny_encoder(latent_dim=4).eval()
    codes = torch.randn(10, 4) * torch.tensor([1.0, 2.0, 3.0, 4.0]) + 5
    encoder.set_code_statistics(codes)
    x = torch.rand(3, 3, 32, 32)
    assert torch.allclose(encoder(x), encoder.forward_normalized(x) * codes.std(0) + codes.mean(0), atol=1e-5)
    assert torch.allclose(encoder.normalize_codes(codes).mean(0), torch.zeros(4), atol=1e-5)


def test_render_set_is_deterministic_and_cached(tmp_path, monkeypatch):
    images, index = render_set(SHAPES[:2], views=2, size=32, seed=3)
    assert images.shape == (4, 32, 32, 3) and images.dtype == np.uint8 and index.tolist() == [0, 0, 1, 1]
    assert not np.array_equal(images[0], images[1])  # two different random views
    again, _ = render_set(SHAPES[:2], views=2, size=32, seed=3)
    assert np.array_equal(images, again)
    keys = ["chair/a", "chair/b"]
    first, _ = load_or_render(tmp_path / "r.npz", keys, SHAPES[:2], 2, 32, 3)
    with monkeypatch.context() as m:
        m.setattr("imaging.dataset.render_set", lambda *a, **k: pytest.fail("rendered again"))
        cached, _ = load_or_render(tmp_path / "r.npz", keys, SHAPES[:2], 2, 32, 3)  # from the file
    assert np.array_equal(first, cached) and np.array_equal(first, images)
    other, _ = load_or_render(tmp_path / "r.npz", keys, SHAPES[:2], 2, 32, 4)  # other seed: re-rendered
    assert not np.array_equal(other, images)
    swapped, _ = load_or_render(tmp_path / "r.npz", keys, SHAPES[1:3], 2, 32, 4)  # the same keys, other shapes
    assert np.array_equal(swapped[:2], render_set(SHAPES[1:2], views=2, size=32, seed=4)[0])


class _FakeDataset:
    def entries(self):
        return [("chair", f"{i:05d}") for i in range(10)]

    def load(self, kind, id):
        return SHAPES[int(id) % len(SHAPES)]


def test_pick_shapes_seeded_subset():
    keys, shapes = pick_shapes(_FakeDataset(), 4, seed=1)
    assert len(keys) == len(shapes) == 4 and keys == sorted(keys)
    assert keys == pick_shapes(_FakeDataset(), 4, seed=1)[0]
    assert len(pick_shapes(_FakeDataset(), None, seed=1)[0]) == 10


def test_learning_rate_schedule_and_split():
    options = TrainOptions(steps=100, lr=1.0, warmup=10)
    assert learning_rate(0, options) == pytest.approx(0.1)
    assert learning_rate(10, options) == pytest.approx(1.0)
    assert learning_rate(100, options) == pytest.approx(0.05)
    held = split_shapes(40, 0.1, seed=0)
    assert held.sum() == 4 and np.array_equal(held, split_shapes(40, 0.1, seed=0))


def _training_data():
    images, index = render_set(SHAPES, views=4, size=32, seed=0)
    codes = torch.randn(len(SHAPES), 6, generator=torch.Generator().manual_seed(0))
    return images, index, codes


def test_tiny_training_reduces_loss():
    images, index, codes = _training_data()
    encoder = tiny_encoder(latent_dim=6)
    encoder.set_code_statistics(codes)
    before = validation_loss(encoder, images, codes[index])
    options = TrainOptions(steps=40, batch_size=8, lr=1e-2, warmup=5, eval_every=10, val_fraction=0.0)
    history = train_encoder(encoder, images, index, codes, options, log=lambda s: None, progress=False)
    assert [h["step"] for h in history] == [10, 20, 30, 40]
    assert validation_loss(encoder, images, codes[index]) < 0.6 * before


def test_resume_continues_exactly(tmp_path):
    images, index, codes = _training_data()
    options = TrainOptions(steps=8, batch_size=4, warmup=2, eval_every=4, checkpoint_every=4)
    torch.manual_seed(0)
    straight = tiny_encoder(latent_dim=6)
    train_encoder(straight, images, index, codes, options, tmp_path / "a", log=lambda s: None, progress=False)
    torch.manual_seed(0)
    first = tiny_encoder(latent_dim=6)
    half = TrainOptions(**{**options.__dict__, "max_minutes": 0.0})  # stops after its first step...
    train_encoder(first, images, index, codes, half, tmp_path / "b", log=lambda s: None, progress=False)
    resumed = tiny_encoder(latent_dim=6)
    history = train_encoder(resumed, images, index, codes, options, tmp_path / "b", resume=True,
                            log=lambda s: None, progress=False)
    assert history[-1]["step"] == 8
    for a, b in zip(straight.state_dict().values(), resumed.state_dict().values()):
        assert torch.allclose(a, b, atol=1e-6)


def test_save_and_load_encoder_in_half_precision(tmp_path):
    encoder = tiny_encoder(latent_dim=5).eval()
    encoder.set_code_statistics(torch.randn(20, 5))
    save_encoder(encoder, tmp_path / "e.pt", {"structurenet": "x", "sha256": "0"})
    loaded, meta = load_encoder(tmp_path / "e.pt")
    assert meta["target"] == {"structurenet": "x", "sha256": "0"}
    x = torch.rand(2, 3, 32, 32)
    assert torch.allclose(loaded(x), encoder(x), atol=0.05)
    with pytest.raises(FileNotFoundError):
        load_encoder(tmp_path / "missing.pt")


def test_image_to_structure_with_tiny_models_returns_valid_shapes(tmp_path):
    structurenet = tiny_structurenet(16)
    model = ImageToStructure(tiny_encoder(latent_dim=16), structurenet)
    rgb = render_shape(SHAPES[0], size=50)
    rgba = np.dstack([rgb, np.full(rgb.shape[:2], 255, np.uint8)])
    grey = rgb[..., 0]
    for image in (rgb, rgba, grey):
        shape = model.predict(image)
        shape.validate()
        assert shape.root.label == "chair"
    assert model.encode([rgb, grey]).shape == (2, 16)
    codes = shape_codes(structurenet, SHAPES, batch_size=3)
    assert codes.shape == (4, 16)


def test_from_pretrained_follows_the_stored_target_and_warns_on_other_weights(tmp_path):
    structurenet = tiny_structurenet(16)
    structurenet.save_pretrained(tmp_path / "sn.pt")
    from imaging.encoder import file_digest

    target = {"structurenet": str(tmp_path / "sn.pt"), "sha256": file_digest(tmp_path / "sn.pt")}
    save_encoder(tiny_encoder(latent_dim=16), tmp_path / "e.pt", target)
    model = ImageToStructure.from_pretrained(tmp_path / "e.pt")
    model.predict(render_shape(SHAPES[1], size=40)).validate()
    save_encoder(tiny_encoder(latent_dim=16), tmp_path / "stale.pt", {**target, "sha256": "0" * 64})
    with pytest.warns(UserWarning, match="retrained"):
        ImageToStructure.from_pretrained(tmp_path / "stale.pt")


def test_structure_loss_is_differentiable_in_the_codes_and_logged():
    from imaging.train import structure_loss

    structurenet = tiny_structurenet(16)
    structurenet.requires_grad_(False)
    codes = structurenet.encode(SHAPES).clone().requires_grad_(True)
    loss = structure_loss(structurenet, codes, SHAPES)
    loss.backward()
    assert loss.ndim == 0 and codes.grad.abs().sum() > 0
    images, index = render_set(SHAPES, views=2, size=32, seed=0)
    options = TrainOptions(steps=2, batch_size=4, warmup=1, eval_every=2, val_fraction=0.0, structure_weight=0.1)
    history = train_encoder(tiny_encoder(latent_dim=16), images, index, shape_codes(structurenet, SHAPES), options,
                            log=lambda s: None, progress=False, structurenet=structurenet, shapes=SHAPES)
    assert history[-1]["structure"] > 0
    with pytest.raises(ValueError, match="StructureNet"):
        train_encoder(tiny_encoder(latent_dim=16), images, index, torch.zeros(4, 16), options, log=lambda s: None,
                      progress=False)


def test_an_image_of_one_colour_or_no_image_is_an_input_error():
    from structedit.errors import InputError

    model = ImageToStructure(tiny_encoder(latent_dim=16), tiny_structurenet(16))
    with pytest.raises(InputError, match="every pixel has one colour"):
        model.predict(np.full((40, 40, 3), 255, np.uint8))
    with pytest.raises(InputError, match="one or more images"):
        model.predict_batch([])
    model.predict(render_shape(tiny_chair(), size=40)).validate()  # a picture of something still reads
