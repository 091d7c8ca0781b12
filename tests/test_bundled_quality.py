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


# --------------------------------------- the real table and storage models, on programs of our own
# Trained on real PartNet tables and cabinets (ShapeAssembly programs, PartNet's vocabulary); checked
# on programs the tests write (shapeassembly_fixtures: four-legged tables, panel cabinets), executed
# and labelled like the real ones. Thresholds between the bundled and the broken weights (measured
# 2026-12-18; ratios to the same baselines as above):
#
# | model: check | bundled | threshold | broken |
# |---|---|---|---|
# | table SN AE / VAE reconstruction: geo / best constant's, st | 0.67 / 1.07, 0.08 / 0.21 | 0.9 / 1.5, 0.5 | shuffled: 2.78 / 2.30, 0.92 |
# | storage SN AE / VAE reconstruction: geo / best constant's, st | 0.59 / 0.66, 0.10 / 0.30 | 0.9, 0.5 | shuffled: 2.02 / 1.65, 0.93 |
# | table StructEdit delta reconstruction: st | 0.00 | 0.10 | shuffled: 0.83 |
# | table StructEdit transfer: geo / Identity's, st / Identity's | 1.14, 0.00 | 1.25, 0.15 | z = 0: 1.39, 0.27; shuffled: 6.7, 5.0 |
# | storage StructEdit delta reconstruction: st | 0.07 | 0.13 | shuffled: 0.20 |
# | storage StructEdit transfer: geo / Identity's, st / Identity's | 1.11, 1.34 | 1.4, 2.0 | z = 0: 1.20, 6.5; shuffled: 1.65, 2.9 |
#
# Where these models lose, the thresholds say so: the table StructureNet VAE does not beat the best
# constant shape on geometry (1.07), and neither real StructEdit beats Identity on transfer geometry,
# the storage one not on structure either (1.34): they follow the example (z = 0 is far worse) but
# disturb the rest of the shape. Their numbers on real test structures are in benchmarks/RESULTS.md.

PROGRAM_CATEGORIES = ("table", "storage")
REAL_PROGRAM_STRUCTURENET = tuple(f"real_{c}_structurenet_{v}" for c in PROGRAM_CATEGORIES for v in ("ae", "vae"))
REAL_PROGRAM_STRUCTEDIT = tuple(f"real_{c}_structedit_vae" for c in PROGRAM_CATEGORIES)


def program_shape(category: str, params: tuple) -> Shape:
    from shapeassembly_fixtures import cabinet_text, table_text
    from structedit.shapeassembly import execute_program, label_program, parse_program

    text = table_text(*params) if category == "table" else cabinet_text(*params)
    return label_program(execute_program(parse_program(text)), category)


# (width, height, depth, leg, top thickness, stretchers) / (width, height, depth, shelves, doors, drawers)
PROGRAM_PARAMS = {"table": [(1.6, 0.8, 1.0, 0.06, 0.05, False), (1.2, 0.75, 0.7, 0.08, 0.04, True),
                            (2.0, 0.74, 0.9, 0.05, 0.06, False), (0.9, 0.7, 0.9, 0.07, 0.05, True),
                            (1.4, 0.5, 0.6, 0.05, 0.04, False), (1.0, 1.0, 0.5, 0.04, 0.03, True)],
                  "storage": [(1.0, 1.5, 0.5, 1, True, 0), (0.8, 0.8, 0.45, 0, False, 3),
                              (1.2, 1.8, 0.4, 3, True, 0), (0.6, 1.0, 0.5, 0, False, 4),
                              (1.5, 0.9, 0.5, 2, False, 0), (0.9, 1.2, 0.6, 1, False, 2),
                              (0.7, 1.6, 0.35, 4, False, 0)]}
# A -> B and C -> D: the same edit on two programs of one family (tables gain or lose stretchers;
# cabinets with doors, with drawers or open gain or lose a shelf)
PROGRAM_EDITS = {"table": lambda p: p[:5] + (True,), "storage": lambda p: p[:3] + (p[3] + 1,) + p[4:]}
PROGRAM_FAMILY = {"table": lambda p: (), "storage": lambda p: (p[4], p[5] > 0)}


@functools.lru_cache(maxsize=None)
def program_shapes(category: str) -> list[Shape]:
    return [program_shape(category, p) for p in PROGRAM_PARAMS[category]]


@functools.lru_cache(maxsize=None)
def program_tuples(category: str) -> tuple[list[Shape], list[Shape], list[Shape], list[Shape]]:
    """(A, B, C, D): each program without the edit and with it, then the next program of its family
    likewise; then the same tuples undone (B -> A applied to D, against C), so that no one edit is
    right for every tuple."""
    edit, family = PROGRAM_EDITS[category], PROGRAM_FAMILY[category]
    plain = [p for p in PROGRAM_PARAMS[category] if edit(p) != p]
    rows = []
    for p in plain:
        kin = [q for q in plain if family(q) == family(p)]
        q = kin[(kin.index(p) + 1) % len(kin)]
        rows.append(tuple(program_shape(category, x) for x in (p, edit(p), q, edit(q))))
    rows += [(b, a, d, c) for a, b, c, d in rows]
    return tuple(list(column) for column in zip(*rows))


def program_best_constant(category: str) -> float:
    shapes = program_shapes(category)
    return min(np.mean([geo_distance(c, s) for s in shapes]) for c in shapes)


# per model: StructureNet (geo / best constant's, st); StructEdit (delta st, transfer geo / Identity's, st / Identity's)
PROGRAM_LIMITS = {"real_table_structurenet_ae": (0.9, 0.5), "real_table_structurenet_vae": (1.5, 0.5),
                  "real_storage_structurenet_ae": (0.9, 0.5), "real_storage_structurenet_vae": (0.9, 0.5),
                  "real_table_structedit_vae": (0.1, 1.25, 0.15), "real_storage_structedit_vae": (0.13, 1.4, 2.0)}


def program_shape_recon_ok(name: str, model: StructureNet) -> tuple[bool, str]:
    category, (geo_ratio, st_limit) = category_of(name), PROGRAM_LIMITS[name]
    shapes = program_shapes(category)
    geo, st = mean_distances(model.reconstruct(shapes), shapes)
    const = program_best_constant(category)
    return geo <= geo_ratio * const and st <= st_limit, f"geo {geo:.4f} st {st:.3f}; best constant {const:.4f}"


def program_delta_recon_ok(name: str, model: StructEdit) -> tuple[bool, str]:
    a, b, _, _ = program_tuples(category_of(name))
    geo, st = mean_distances(model.reconstruct(a, b), b)
    return st <= PROGRAM_LIMITS[name][0], f"geo {geo:.4f} st {st:.3f}"


def program_transfer_ok(name: str, model: StructEdit) -> tuple[bool, str]:
    _, geo_ratio, st_ratio = PROGRAM_LIMITS[name]
    a, b, c, d = program_tuples(category_of(name))
    geo, st = mean_distances(model.transfer(a, b, c), d)
    geo_id, st_id = mean_distances(c, d)
    return geo <= geo_ratio * geo_id and st <= st_ratio * st_id, f"geo {geo:.4f} st {st:.3f}; Identity {geo_id:.4f} {st_id:.3f}"


def category_of(name: str) -> str:
    return name.split("_")[1]


# ------------------------------------------------------------------------- the checks per bundled model

STRUCTEDIT = ("structedit_vae", "structedit_ae")
STRUCTURENET = ("structurenet_ae", "structurenet_vae")
# (bundled name, check): the synthetic-world models with their checks, the real-chair ones with theirs
TRANSFER_CHECKS = ([(name, transfer_ok) for name in STRUCTEDIT] + [(REAL_STRUCTEDIT, real_transfer_ok)]
                   + [(name, functools.partial(program_transfer_ok, name)) for name in REAL_PROGRAM_STRUCTEDIT])
DELTA_CHECKS = ([(name, delta_recon_ok) for name in STRUCTEDIT] + [(REAL_STRUCTEDIT, real_delta_recon_ok)]
                + [(name, functools.partial(program_delta_recon_ok, name)) for name in REAL_PROGRAM_STRUCTEDIT])
SHAPE_CHECKS = ([(name, shape_recon_ok) for name in STRUCTURENET] + [(name, real_shape_recon_ok) for name in REAL_STRUCTURENET]
                + [(name, functools.partial(program_shape_recon_ok, name)) for name in REAL_PROGRAM_STRUCTURENET])


@pytest.mark.parametrize("name, check", TRANSFER_CHECKS)
def test_structedit_transfers_the_example_edit(name, check):
    ok, text = check(StructEdit.from_pretrained(name))
    assert ok, text


@pytest.mark.parametrize("name, check", TRANSFER_CHECKS)
def test_transfer_check_fails_for_shuffled_weights(name, check):
    ok, text = check(shuffled(StructEdit.from_pretrained(name)))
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


# ----------------------------------------- thin parts in generated edits (``StructEdit.debias``)


def thin_size_doubled(model: StructEdit, shapes: list[Shape]) -> float:
    """The share of leaves kept by 16 generated deltas per shape whose thinnest size at least doubles
    or halves."""
    from structedit.delta import KEEP

    changes = []
    for i, shape in enumerate(shapes):
        for delta in model.generate_deltas(shape, 16, seed=i):
            for j, part in enumerate(shape.parts()):
                if not part.children and delta.types[j] == KEEP:
                    axis = 3 + int(np.argmin(part.box[3:6]))
                    size = max(part.box[axis], 1e-3)
                    changes.append(abs(np.log(max(part.box[axis] + delta.box_deltas[j, axis], 1e-3) / size)))
    return float(np.mean(np.array(changes) > np.log(2)))


@pytest.mark.parametrize("name", REAL_PROGRAM_STRUCTEDIT)
def test_debiased_edits_keep_thin_parts_thin_more_often(name):
    # the table editor thickens thin stretchers 4x in its raw edits (benchmarks/part_proportions.py);
    # measured on these programs: tables 0.249 raw -> 0.182 debiased, cabinets 0.704 -> 0.626
    model = StructEdit.from_pretrained(name)
    shapes = program_shapes(category_of(name))
    model.debias = False
    raw = thin_size_doubled(model, shapes)
    model.debias = True
    debiased = thin_size_doubled(model, shapes)
    assert debiased < raw - 0.04, f"thinnest sizes doubled or halved: {debiased:.3f} debiased, {raw:.3f} raw"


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
