"""Output files people can look at: RGB on every PLY point, a preview with two views, a legend and
the example pair."""
import numpy as np

from pipeline import EditPipeline, PointCloud, read_cloud
from pipeline.outputs import write_result
from pipeline.preview import TILE, TITLE_HEIGHT, VIEWS, legend, part_colors, preview_image, result_panels

from pipeline_fixtures import DeltaEditor, OracleSegmenter, chair, identity_delta, labelled_cloud, leaf


def run(cloud, examples=False):
    stretcher = leaf("bar_stretcher", (0, -0.45, 0), (0.5, 0.04, 0.04))
    delta = identity_delta(chair())
    delta.added.append((2, stretcher))
    shown = chair()  # example B: the chair with the stretcher (an example pair that changes nothing transfers nothing)
    shown.root.children[1].children.append(stretcher.copy())
    example_b, _ = labelled_cloud(shown, len(cloud) + 100, seed=5)
    pipe = EditPipeline(OracleSegmenter((chair(), cloud.points), (shown, example_b)), DeltaEditor(delta))
    if examples:
        return pipe.transfer(cloud, example_b, cloud)
    return pipe.generate(cloud, n=2)


def test_ply_outputs_carry_part_colours_when_the_input_has_none(tmp_path):
    points, _ = labelled_cloud(chair(), 1500)
    result = run(PointCloud(points))
    write_result(result, tmp_path, "c", ".ply", preview=False)
    out = read_cloud(tmp_path / "c_edit_00.ply")
    assert out.colors is not None and {"part", "is_new"} <= set(out.properties)
    np.testing.assert_array_equal(out.colors, part_colors(result.shapes[0])[out.properties["part"]])
    assert out.properties["is_new"].any()


def test_an_edits_json_node_ids_are_its_clouds_part_values(tmp_path):
    from structedit import load_shape

    points, _ = labelled_cloud(chair(), 1500)
    result = run(PointCloud(points))  # every edit adds a stretcher: a node the source has no id for
    write_result(result, tmp_path, "c", ".ply", preview=False)
    shape = load_shape(tmp_path / "c_edit_00_shape.json")
    ids = [p.id for p in shape.parts()]
    assert ids == list(range(len(ids)))  # unique, no gaps
    out = read_cloud(tmp_path / "c_edit_00.ply")
    labels = {p.id: p.label for p in shape.parts()}
    new = out.properties["is_new"] == 1
    assert {labels[int(k)] for k in np.unique(out.properties["part"][new])} == {"bar_stretcher"}
    assert [p.id for p in result.shapes[0].parts()] != ids  # the result in memory is not renumbered


def test_ply_outputs_keep_the_inputs_colours(tmp_path):
    points, part = labelled_cloud(chair(), 1500)
    colors = np.stack([part * 25, 255 - part * 25, np.full_like(part, 7)], axis=1).astype(np.uint8)
    result = run(PointCloud(points, colors=colors))
    write_result(result, tmp_path, "c", ".ply", preview=False)
    out = read_cloud(tmp_path / "c_edit_00.ply")
    old = out.properties["is_new"] == 0
    assert set(map(tuple, out.colors[old])) <= set(map(tuple, colors))
    assert (out.colors[:, 2] == 7).all()  # new points take a real part's colours too


def test_preview_has_two_views_the_example_pair_and_a_legend():
    points, _ = labelled_cloud(chair(), 1500)
    result = run(PointCloud(points), examples=True)
    panels = result_panels(result)
    assert [p.kind for p in panels] == ["example", "example", "source", "edit"]
    image = preview_image(result)
    cell = TITLE_HEIGHT + len(VIEWS) * TILE
    assert image.shape[1] == 4 * TILE and image.shape[0] > cell
    entries = legend(panels)
    assert {"leg", "chair_seat", "bar_stretcher"} <= {label for label, _ in entries}
    strip = image[cell:].reshape(-1, 3)
    for _, color in entries:
        assert (strip == color).all(axis=1).sum() >= 100  # a swatch of every label
    first, second = image[TITLE_HEIGHT:TITLE_HEIGHT + TILE], image[TITLE_HEIGHT + TILE:cell]
    assert (first != 255).any() and (second != 255).any() and not np.array_equal(first, second)


def test_the_preview_and_viewer_show_at_most_max_edits_shown(monkeypatch):
    import pipeline.preview

    points, _ = labelled_cloud(chair(), 1500)
    result = run(PointCloud(points))  # two edits
    monkeypatch.setattr(pipeline.preview, "MAX_EDITS_SHOWN", 1)
    panels = result_panels(result)
    assert [p.kind for p in panels] == ["source", "edit"] and "the first 1 of 2 edits shown" in panels[0].info


def test_no_legend_label_runs_into_the_next():
    import cv2

    from pipeline.preview import legend_spots

    labels = ["back_surface_horizontal_bar", "leg", "back_frame_vertical_bar", "chair_seat", "arm_sofa_style"] * 3
    spots = legend_spots(labels, 5 * TILE)
    assert len({y for _, y in spots}) > 1  # more than one row
    for (label, (x, y)), (_, (x_next, y_next)) in zip(zip(labels, spots), zip(labels[1:], spots[1:])):
        if y_next == y:
            assert x + 18 + cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, 0.4, 1)[0][0] < x_next
        assert x_next + 18 <= 5 * TILE
