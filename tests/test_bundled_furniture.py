"""The bundled furniture segmenter on clouds built here: a table, a cabinet and a chair are each
taken for their category and get the parts of their category (these fail with random weights).
The cabinet's drawer fronts come out as drawer fronts or door surfaces: the bundled model mixes the
two flat front panels up; the splinters of its panels rejoin them (``merge_fragments``)."""
import numpy as np
import pytest

from structedit.shape import Part, Shape
from structedit.taxonomy import load_taxonomy

from pipeline_fixtures import box, chair, labelled_cloud, leaf, table


def cabinet() -> Shape:
    """A cabinet of storage furniture: a frame of five panels and three drawers with fronts."""
    w, h, d = 0.8, 1.0, 0.45
    panels = [leaf("top_panel", (0, h / 2, 0), (w, 0.03, d)), leaf("bottom_panel", (0, -h / 2, 0), (w, 0.03, d)),
              leaf("vertical_side_panel", (-w / 2, 0, 0), (0.03, h, d)),
              leaf("vertical_side_panel", (w / 2, 0, 0), (0.03, h, d)),
              leaf("back_panel", (0, 0, -d / 2), (w, h, 0.02))]
    drawers = []
    for y in (-0.32, 0.0, 0.32):
        front = box((0, y, d / 2), (w - 0.04, 0.3, 0.03))
        drawers.append(Part("drawer", front, [Part("drawer_box", front, [Part("drawer_front", front)])]))
    frame = box((0, 0, 0), (w, h, d))
    root = Part("storage_furniture", frame, [Part("cabinet", frame, [Part("cabinet_frame", frame, panels), *drawers])])
    return Shape(root, load_taxonomy("partnet_storage"), name="hand_cabinet")


@pytest.fixture(scope="module")
def furniture_segmenter():
    from segmentation import PartSegmenter

    return PartSegmenter.from_pretrained("furniture_segmenter")


def segment(segmenter, shape, seed=0):
    points, _ = labelled_cloud(shape, 4000, seed)
    points = points + np.random.default_rng(seed).normal(scale=0.003, size=points.shape)
    return segmenter.segment(points, seed=seed).shape


@pytest.mark.slow
def test_a_table_is_taken_for_a_table_with_a_top_and_legs(furniture_segmenter):
    shape = segment(furniture_segmenter, table())
    assert shape.root.label == "table"
    labels = [p.label for p in shape.leaves()]
    assert "board" in labels and labels.count("leg") >= 3


@pytest.mark.slow
def test_a_cabinet_is_taken_for_storage_furniture_with_fronts_and_sides(furniture_segmenter):
    shape = segment(furniture_segmenter, cabinet())
    assert shape.root.label == "storage_furniture"
    labels = [p.label for p in shape.leaves()]
    fronts = labels.count("drawer_front") + labels.count("cabinet_door_surface")  # the model mixes the two up
    assert fronts >= 2 and "vertical_side_panel" in labels and "top_panel" in labels
    assert len(labels) <= 10  # 8 true leaves; the panels' splinters rejoin them (13-14 leaves without)


@pytest.mark.slow
def test_a_chair_is_taken_for_a_chair(furniture_segmenter):
    assert segment(furniture_segmenter, chair()).root.label == "chair"


@pytest.mark.slow
def test_the_bundled_pipeline_edits_a_table_as_a_table():
    from pipeline import EditPipeline

    points, _ = labelled_cloud(table(), 4000, 1)
    result = EditPipeline.from_pretrained().generate(points, n=3)
    assert result.source.shape.root.label == "table"
    assert all(s.root.label == "table" for s in result.shapes) and len(result.clouds) == 3
