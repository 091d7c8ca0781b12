"""The bundled image encoder on a render of an unseen synthetic chair (a missing file fails)."""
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
