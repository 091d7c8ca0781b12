"""The bundled image encoders on renders of shapes they never saw: a synthetic chair; chairs, a
table and a cabinet built here for the encoders trained on real structures (a missing file fails)."""
from pathlib import Path

import pytest

import imaging
from imaging.camera import Camera
from imaging.render import render_shape
from structedit.distances import geo_distance
from structedit.synthetic import build_shape, source_params

WEIGHTS = Path(imaging.__file__).parent / "weights" / "image_encoder.pt"


@pytest.mark.slow
def test_bundled_encoder_recovers_a_test_chair():
    from imaging.image_to_structure import ImageToStructure

    assert WEIGHTS.is_file(), "the bundled imaging/weights/image_encoder.pt is missing"
    model = ImageToStructure.from_pretrained()
    truth = build_shape("chair", source_params(0, "chair", 199), 30)  # a test source of the default synth set
    photo = render_shape(truth, Camera(azimuth=35, elevation=20), 240, colors="shaded")
    predicted = model.predict(photo)
    predicted.validate()
    assert predicted.root.label == "chair" and len(predicted.leaves()) >= 4
    assert geo_distance(truth, predicted) < 0.12  # about 0.07 with the weights of 2026-12-13


@pytest.mark.slow
def test_bundled_chair_encoder_tells_an_armchair_from_a_plain_chair():
    """Hand-built chairs (pipeline_fixtures) from three views: the plain chair is read without arms,
    the armchair with both arms and a stretcher; a random-weights encoder gives one fixed shape, a
    plain chair, for both (measured when the file was bundled; the synthetic-world encoder gives
    the plain chair arms)."""
    from imaging.image_to_structure import ImageToStructure
    from pipeline_fixtures import armchair, chair

    path = WEIGHTS.parent / "chair_image_encoder.pt"
    assert path.is_file(), "the bundled imaging/weights/chair_image_encoder.pt is missing"
    model = ImageToStructure.from_pretrained("chair_image_encoder")
    for azimuth, elevation in ((35, 20), (-30, 25), (120, 15)):
        camera = Camera(azimuth=azimuth, elevation=elevation)
        plain, arms = (model.predict(render_shape(s, camera, 240, colors="shaded")) for s in (chair(), armchair()))
        plain_labels, arm_labels = ([p.label for p in s.leaves()] for s in (plain, arms))
        assert plain.root.label == "chair" and "armrest" not in plain_labels and plain_labels.count("leg") == 4
        assert arm_labels.count("armrest") >= 2 and "bar_stretcher" in arm_labels


@pytest.mark.slow
def test_bundled_table_encoder_reads_a_top_on_four_legs():
    """A hand-built table (a top on four legs, pipeline_fixtures) from three views: each prediction
    is a table with a board and at least four legs; a random-weights encoder gives one fixed shape
    with one leg (measured when the file was bundled)."""
    from imaging.image_to_structure import ImageToStructure
    from pipeline_fixtures import table
    from structedit.distances import struct_distance

    path = WEIGHTS.parent / "table_image_encoder.pt"
    assert path.is_file(), "the bundled imaging/weights/table_image_encoder.pt is missing"
    model = ImageToStructure.from_pretrained("table_image_encoder")
    truth = table()
    for azimuth, elevation in ((35, 20), (-30, 25), (120, 15)):
        predicted = model.predict(render_shape(truth, Camera(azimuth=azimuth, elevation=elevation), 240, colors="shaded"))
        predicted.validate()
        labels = [p.label for p in predicted.leaves()]
        assert predicted.root.label == "table" and "board" in labels and labels.count("leg") >= 4
        assert struct_distance(truth, predicted) < 1.5  # 0.0-1.4 with the bundled weights, 1.64 with random ones


@pytest.mark.slow
def test_bundled_storage_encoder_beats_the_best_constant_cabinet_on_unseen_cabinets():
    """Twelve cabinets of the furniture world (`synth --family furniture --seed 1`: other part
    shapes than the real structures the encoder was trained on), one render each: the
    predictions are cabinets, nearer in geometry than the best constant cabinet (the one of the
    twelve nearest to all: an oracle). Measured when the file was bundled: 0.68 of the constant's
    distance; with its weights shuffled (test_bundled_quality.shuffled) 1.19."""
    import numpy as np

    from imaging.image_to_structure import ImageToStructure
    from structedit.synthetic.furniture.writer import build_solids

    path = WEIGHTS.parent / "storage_image_encoder.pt"
    assert path.is_file(), "the bundled imaging/weights/storage_image_encoder.pt is missing"
    model = ImageToStructure.from_pretrained("storage_image_encoder")
    truths = [build_solids("storage", 1, i)[0] for i in range(60, 72)]
    predicted = [model.predict(render_shape(t, Camera(azimuth=35, elevation=20), 240, colors="shaded")) for t in truths]
    assert all(p.root.label == "storage_furniture" for p in predicted)
    constant = min(np.mean([geo_distance(t, c) for t in truths]) for c in truths)
    assert np.mean([geo_distance(t, p) for t, p in zip(truths, predicted)]) < 0.85 * constant


def test_an_encoder_paired_with_another_structurenet_warns():
    import warnings

    from imaging.image_to_structure import ImageToStructure

    with pytest.warns(UserWarning, match="trained for other StructureNet weights"):
        ImageToStructure.from_pretrained("image_encoder", "real_chair_structurenet_ae")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # its own StructureNet, named or by default: no warning
        ImageToStructure.from_pretrained("image_encoder", "structurenet_ae")
        ImageToStructure.from_pretrained("image_encoder")
