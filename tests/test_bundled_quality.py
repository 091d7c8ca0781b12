"""Quality of every bundled model on held-out synthetic shapes, built in memory.

The shapes come from the test sources (150-199) of the set the bundled models were trained on
(``structedit synth --sources 200 --seed 0``; ``structedit.synthetic``), so no file is read but the
weights. Each check compares a model with a baseline that ignores what the model should use:

- StructEdit transfer (A -> B applied to C, against the true D) with the Identity edit (D ~ C);
- StructEdit reconstruction of deltas (A + dec(enc(A, B - A)) against B) with the unedited A;
- StructureNet reconstruction (decode(encode(S)) against S) with the best constant shape (the
  one test shape nearest to all the others: an oracle no model can see);
- image -> structure on renders of test shapes with that best constant shape;
- segmentation mIoU on randomised test clouds (``segmentation.evaluate``), against a floor.

Every check runs twice: on the bundled weights, where it must pass, and on the same weights with
the values of every tensor shuffled (the same shapes and value distributions, the learned
structure gone), where it must fail; the transfer check must also fail when the example edit is
thrown away (the code of A -> B replaced by z = 0). Thresholds sit between the two; measured on
2026-12-18 with today's geo_distance (ratios to the baseline; with independent samples per shape,
issue 22's distances, the bundled ratios rise to 0.62 for transfer, 0.49-0.51 for delta
reconstruction and stay 0.22 for StructureNet, still within the thresholds):

| check | bundled | threshold | broken |
|---|---|---|---|
| transfer: geo / Identity's, st / Identity's | 0.57-0.60, 0.00 | 0.80, 0.25 | z = 0: 1.15-1.44, 0.70-0.88; shuffled: 2.8-3.0, 2.2-4.2 |
| delta reconstruction: geo / unedited's, st | 0.38-0.43, 0.00 | 0.70, 0.10 | shuffled: 2.7-2.8, >= 0.92 |
| StructureNet reconstruction: geo / best constant's, st | 0.22-0.28, 0.00 | 0.50, 0.10 | shuffled: 1.5-2.4, >= 0.90 |
| image -> structure: geo / best constant's, st | 0.50, 0.31 | 0.85, 0.60 | shuffled encoder: 1.12, 0.99 |
| segmentation mIoU, 3 clouds | 0.950 | 0.80 | shuffled: 0.006 |

Weights replaced by Gaussian noise (std 0.1) fail every check too (measured once, not a test).
"""
from __future__ import annotations

import functools

import numpy as np
import pytest
import torch

from structedit import StructEdit, StructureNet, geo_distance, struct_distance
from structedit.shape import Shape
from structedit.synthetic import KINDS, NUM_VARIANTS, build_shape, source_params
from structedit.synthetic.transfer import sample_tuples

pytestmark = pytest.mark.slow

SEED = 0  # `structedit synth --seed 0`: the bundled models' data
TEST_SOURCES = range(150, 200)  # its test split (the last quarter of 200 sources)
TUPLES_PER_KIND = 8
RECON_SHAPES = ((151, 5), (170, 40), (199, 77), (185, 93))  # (test source, variant) per kind


@functools.lru_cache(maxsize=None)
def held_out(kind: str, shape_id: int) -> Shape:
    """A shape of the bundled models' test split, by its id in that set (source * 96 + variant)."""
    source, variant = divmod(shape_id, NUM_VARIANTS)
    assert source in TEST_SOURCES
    return build_shape(kind, source_params(SEED, kind, source), variant)


@functools.lru_cache(maxsize=None)
def transfer_tuples() -> tuple[list[Shape], list[Shape], list[Shape], list[Shape]]:
    """(A, B, C, D) lists: the first tuples of each kind's transfer list of that set."""
    rows = [tuple(held_out(kind, i) for i in t)
            for kind in KINDS for t in sample_tuples(kind, TEST_SOURCES, SEED, TUPLES_PER_KIND)]
    return tuple(list(column) for column in zip(*rows))


@functools.lru_cache(maxsize=None)
def recon_shapes() -> list[Shape]:
    return [held_out(kind, s * NUM_VARIANTS + v) for kind in KINDS for s, v in RECON_SHAPES]


@functools.lru_cache(maxsize=None)
def best_constant_error() -> float:
    """Mean geo distance to ``recon_shapes`` of the one among them nearest to all the others."""
    shapes = recon_shapes()
    return min(np.mean([geo_distance(c, s) for s in shapes]) for c in shapes)


def mean_distances(outputs: list[Shape], truths: list[Shape]) -> tuple[float, float]:
    """(mean geo_distance, mean struct_distance(truth, output))."""
    return (float(np.mean([geo_distance(t, o) for o, t in zip(outputs, truths)])),
            float(np.mean([struct_distance(t, o) for o, t in zip(outputs, truths)])))


def shuffled(module: torch.nn.Module, seed: int = 0) -> torch.nn.Module:
    """``module`` with the values of each floating tensor of its state (weights and buffers)
    randomly permuted: random tensors of the same shapes and value distributions."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for tensor in module.state_dict().values():
            if tensor.is_floating_point():
                flat = tensor.flatten()
                tensor.copy_(flat[torch.randperm(flat.numel(), generator=g)].view_as(tensor))
    return module


def transfer_ok(model: StructEdit) -> tuple[bool, str]:
    a, b, c, d = transfer_tuples()
    geo, st = mean_distances(model.transfer(a, b, c), d)
    geo_id, st_id = mean_distances(c, d)
    return geo <= 0.8 * geo_id and st <= 0.25 * st_id, f"geo {geo:.4f} st {st:.3f}; Identity {geo_id:.4f} {st_id:.3f}"


def delta_recon_ok(model: StructEdit) -> tuple[bool, str]:
    a, b, _, _ = transfer_tuples()
    geo, st = mean_distances(model.reconstruct(a, b), b)
    geo_id, st_id = mean_distances(a, b)
    return geo <= 0.7 * geo_id and st <= 0.1, f"geo {geo:.4f} st {st:.3f}; unedited {geo_id:.4f} {st_id:.3f}"


def shape_recon_ok(model: StructureNet) -> tuple[bool, str]:
    shapes = recon_shapes()
    geo, st = mean_distances(model.reconstruct(shapes), shapes)
    const = best_constant_error()
    return geo <= 0.5 * const and st <= 0.1, f"geo {geo:.4f} st {st:.3f}; best constant {const:.4f}"


# ------------------------------------------------------ the real-chair models, on synthetic shapes
# They were trained on real PartNet chairs (ShapeAssembly programs, in the synthetic vocabulary), so
# these held-out synthetic shapes are outside what they saw: the checks are looser, set between the
# bundled weights and broken ones (measured 2026-12-18; ratios to the same baselines as above):
#
# | check | bundled | threshold | broken |
# |---|---|---|---|
# | StructureNet AE / VAE reconstruction: geo / best constant's, st | 0.69 / 0.83, 0.21 / 0.32 | 0.90, 0.50 | shuffled: 1.30 / 1.17, 0.93 |
# | StructEdit delta reconstruction: st | 0.26 | 0.45 | shuffled: 0.65 |
# | StructEdit transfer: st / Identity's | 0.64 | 0.85 | z = 0: 1.82 |
#
# On geometry the real StructEdit does not beat the unedited shape on these synthetic deltas (geo
# 0.115 against 0.063): its numbers on real chairs are in benchmarks/RESULTS.md.

REAL_STRUCTURENET = ("real_chair_structurenet_ae", "real_chair_structurenet_vae")
REAL_STRUCTEDIT = "real_chair_structedit_vae"


def real_shape_recon_ok(model: StructureNet) -> tuple[bool, str]:
    shapes = recon_shapes()
    geo, st = mean_distances(model.reconstruct(shapes), shapes)
    const = best_constant_error()
    return geo <= 0.9 * const and st <= 0.5, f"geo {geo:.4f} st {st:.3f}; best constant {const:.4f}"


def real_delta_recon_ok(model: StructEdit) -> tuple[bool, str]:
    a, b, _, _ = transfer_tuples()
    geo, st = mean_distances(model.reconstruct(a, b), b)
    return st <= 0.45, f"geo {geo:.4f} st {st:.3f}"


def real_transfer_ok(model: StructEdit) -> tuple[bool, str]:
    a, b, c, d = transfer_tuples()
    _, st = mean_distances(model.transfer(a, b, c), d)
    _, st_id = mean_distances(c, d)
    return st <= 0.85 * st_id, f"st {st:.3f}; Identity {st_id:.3f}"


# ------------------------------------------------------------------------- the checks per bundled model

STRUCTEDIT = ("structedit_vae", "structedit_ae")
STRUCTURENET = ("structurenet_ae", "structurenet_vae")
# (bundled name, check): the synthetic-world models with their checks, the real-chair ones with theirs
TRANSFER_CHECKS = [(name, transfer_ok) for name in STRUCTEDIT] + [(REAL_STRUCTEDIT, real_transfer_ok)]
DELTA_CHECKS = [(name, delta_recon_ok) for name in STRUCTEDIT] + [(REAL_STRUCTEDIT, real_delta_recon_ok)]
SHAPE_CHECKS = [(name, shape_recon_ok) for name in STRUCTURENET] + [(name, real_shape_recon_ok) for name in REAL_STRUCTURENET]


@pytest.mark.parametrize("name, check", TRANSFER_CHECKS)
def test_structedit_transfer_beats_identity(name, check):
    ok, text = check(StructEdit.from_pretrained(name))
    assert ok, text


@pytest.mark.parametrize("name", STRUCTEDIT)
def test_transfer_check_fails_for_shuffled_weights(name):
    ok, text = transfer_ok(shuffled(StructEdit.from_pretrained(name)))
    assert not ok, text


@pytest.mark.parametrize("name, check", TRANSFER_CHECKS)
def test_transfer_check_fails_when_the_example_is_ignored(name, check, monkeypatch):
    model = StructEdit.from_pretrained(name)
    monkeypatch.setattr(model, "encode_delta",
                        lambda sources, deltas: torch.zeros(len(sources), model.config.feature_size))
    ok, text = check(model)
    assert not ok, text


@pytest.mark.parametrize("name, check", DELTA_CHECKS)
def test_structedit_reconstructs_deltas(name, check):
    ok, text = check(StructEdit.from_pretrained(name))
    assert ok, text


@pytest.mark.parametrize("name, check", DELTA_CHECKS)
def test_delta_reconstruction_check_fails_for_shuffled_weights(name, check):
    ok, text = check(shuffled(StructEdit.from_pretrained(name)))
    assert not ok, text


@pytest.mark.parametrize("name, check", SHAPE_CHECKS)
def test_structurenet_reconstructs_shapes(name, check):
    ok, text = check(StructureNet.from_pretrained(name))
    assert ok, text


@pytest.mark.parametrize("name, check", SHAPE_CHECKS)
def test_shape_reconstruction_check_fails_for_shuffled_weights(name, check):
    ok, text = check(shuffled(StructureNet.from_pretrained(name)))
    assert not ok, text


# ------------------------------------------------------------------------------ image -> structure

IMAGE_SHAPES = 3  # per kind: the first RECON_SHAPES of each kind


def image_ok(model) -> tuple[bool, str]:
    """Renders of test shapes (training-range views and randomisation, fresh seeds) -> shapes."""
    from imaging.augment import TRAIN_VIEWS
    from imaging.evaluate import test_render

    shapes = [s for i, s in enumerate(recon_shapes()) if i % len(RECON_SHAPES) < IMAGE_SHAPES]
    images = [test_render(s, np.random.default_rng([SEED, 7, i]), TRAIN_VIEWS) for i, s in enumerate(shapes)]
    geo, st = mean_distances(model.predict_batch(images), shapes)
    const = best_constant_error()
    return geo <= 0.85 * const and st <= 0.6, f"geo {geo:.4f} st {st:.3f}; best constant {const:.4f}"


def image_model(shuffle: bool):
    from imaging.image_to_structure import ImageToStructure

    model = ImageToStructure.from_pretrained()
    if shuffle:
        shuffled(model.encoder)  # the StructureNet decoder stays trained: this checks the encoder
    return model


def test_image_encoder_beats_the_best_constant_shape():
    ok, text = image_ok(image_model(shuffle=False))
    assert ok, text


def test_image_check_fails_for_a_shuffled_encoder():
    ok, text = image_ok(image_model(shuffle=True))
    assert not ok, text


# ------------------------------------------------------------------------------------ segmentation

class InMemorySet:
    """The few members of the dataset interface ``segmentation.evaluate`` uses, over ``held_out``."""

    def __init__(self):
        self.taxonomy = recon_shapes()[0].taxonomy

    def load(self, kind: str, shape_id: str) -> Shape:
        return held_out(kind, int(shape_id))


SEGMENT_ENTRIES = [(kind, str(s * NUM_VARIANTS + v)) for kind in KINDS for s, v in RECON_SHAPES[:1]]


def segmentation_ok(segmenter) -> tuple[bool, str]:
    from segmentation.evaluate import evaluate_segmenter

    result = evaluate_segmenter(segmenter, InMemorySet(), SEGMENT_ENTRIES, points=4096, seed=SEED, progress=False)
    return result["miou"] >= 0.8, f"mIoU {result['miou']:.4f} over {len(SEGMENT_ENTRIES)} clouds"


def segmenter(shuffle: bool):
    from segmentation.segmenter import PartSegmenter

    model = PartSegmenter.from_pretrained()
    if shuffle:
        shuffled(model.model)
    return model


def test_segmenter_miou_on_held_out_clouds():
    ok, text = segmentation_ok(segmenter(shuffle=False))
    assert ok, text


def test_segmentation_check_fails_for_shuffled_weights():
    ok, text = segmentation_ok(segmenter(shuffle=True))
    assert not ok, text
