"""The bundled image encoders on renders of shapes they never saw: a synthetic chair, and a table
built here for the table encoder (a missing file fails)."""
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
