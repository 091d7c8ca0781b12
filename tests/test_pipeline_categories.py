"""EditPipeline across categories: the furniture segmenter tells a chair from a table; a chair is
segmented again by the chair segmenter; each category gets its own editor."""
import numpy as np
import pytest

from pipeline import EditPipeline
from structedit.delta import DELETE, compute_delta
from structedit.errors import InputError

from pipeline_fixtures import DeltaEditor, OracleSegmenter, chair, identity_delta, labelled_cloud, table


def table_without_a_leg():
    delta = identity_delta(table())
    delta.types[10] = DELETE
    return delta


def pipeline(**options):
    chair_points, _ = labelled_cloud(chair(), 1500, seed=1)
    table_points, _ = labelled_cloud(table(), 1600, seed=2)
    chair_segmenter = OracleSegmenter((chair(), chair_points))
    furniture = OracleSegmenter((chair(), chair_points), (table(), table_points))
    editors = {"table": DeltaEditor(table_without_a_leg())}
    pipe = EditPipeline(chair_segmenter, DeltaEditor(identity_delta(chair())), furniture_segmenter=furniture,
                        editors=editors, contact=False, **options)
    return pipe, chair_points, table_points


def test_a_table_is_segmented_and_edited_as_a_table():
    pipe, _, table_points = pipeline()
    result = pipe.generate(table_points, n=2)
    assert result.source.shape.root.label == "table"
    assert pipe.segmenter.calls == []  # the chair segmenter never saw it
    assert all(s.parts_deleted == 1 for s in result.summaries)  # the table editor's edit: one leg less
    assert len(result.clouds[0].points) < len(table_points)


def test_a_chair_goes_on_to_the_chair_segmenter_and_editor():
    pipe, chair_points, _ = pipeline()
    result = pipe.generate(chair_points, n=1)
    assert pipe.segmenter.calls == [len(chair_points)]
    assert result.source.shape.root.label == "chair"
    assert result.summaries[0].parts_deleted == 0  # the chair editor's identity edit


def test_a_chair_is_segmented_at_the_turn_the_furniture_segmenter_found():
    pipe, chair_points, table_points = pipeline()
    furniture = pipe.component("furniture_segmenter")
    furniture.found_yaw = 0.7
    pipe.segment(chair_points)
    assert pipe.segmenter.yaws == [0.7]  # no second search
    tall = table_points * [1.0, 6.0, 1.0]  # taken for a table, too tall for one: the chair path searches itself
    furniture.shapes = {len(tall): table()}
    pipe.segment(tall)
    pipe.category = "chair"  # named by the user: the furniture segmenter is not asked
    pipe.segment(chair_points)
    assert pipe.segmenter.yaws == [0.7, None, None]


def test_a_transfer_across_categories_is_refused():
    pipe, chair_points, table_points = pipeline()
    with pytest.raises(InputError, match="within one category"):
        pipe.transfer(table_points, table_points, chair_points)


def test_a_category_without_an_editor_is_refused_with_its_name():
    pipe, _, table_points = pipeline()
    del pipe._components["editor:table"]
    assert pipe.categories() == ["chair"]
    with pytest.raises(InputError, match="no editor for a table: this pipeline edits chair"):
        pipe.generate(table_points, n=1)


def test_without_a_furniture_segmenter_every_cloud_is_a_chair():
    chair_points, _ = labelled_cloud(chair(), 1500, seed=1)
    pipe = EditPipeline(OracleSegmenter((chair(), chair_points)), DeltaEditor(identity_delta(chair())), contact=False)
    assert not pipe.has("furniture_segmenter")
    assert pipe.generate(chair_points, n=1).source.shape.root.label == "chair"
    assert pipe.segmenter.calls == [len(chair_points)]


def test_the_bundled_pipeline_routes_tables_to_the_bundled_table_editor():
    pipe = EditPipeline.from_pretrained()
    assert pipe.categories() == ["chair", "storage_furniture", "table"]
    assert EditPipeline.from_pretrained(furniture_segmenter=None).has("furniture_segmenter") is False
    editor = pipe.editor_for(table())
    assert editor.taxonomy.name == "partnet_table"
    assert np.isfinite(editor.generate_deltas(table(), 1)[0].box_deltas).all()
    assert editor.debias and not pipe.editor.debias  # the table editor's sizes debiased, the chair editor's raw


def test_a_named_category_skips_the_search_or_the_furniture_segmenter():
    chair_points, _ = labelled_cloud(chair(), 1500, seed=1)
    table_points, _ = labelled_cloud(table(), 1600, seed=2)
    furniture = OracleSegmenter((table(), table_points))
    pipe = EditPipeline(OracleSegmenter((chair(), chair_points)), DeltaEditor(identity_delta(chair())),
                        furniture_segmenter=furniture, editors={"table": DeltaEditor(table_without_a_leg())},
                        contact=False, category="table")
    assert pipe.segment(table_points).shape.root.label == "table" and furniture.asked == "table"
    pipe.category = "chair"
    assert pipe.segment(chair_points).shape.root.label == "chair"
    assert pipe.segmenter.calls == [len(chair_points)] and pipe.component("furniture_segmenter") is furniture
    bare = EditPipeline(OracleSegmenter((chair(), chair_points)), DeltaEditor(identity_delta(chair())), category="table")
    with pytest.raises(InputError, match="needs the furniture segmenter"):
        bare.segment(chair_points)


def test_a_cloud_taken_for_a_table_but_taller_than_any_table_goes_to_the_chair_path():
    from segmentation.recogniser import TALLEST_TABLE, height_over_width

    pipe, _, table_points = pipeline()
    tall = table_points * [1.0, 6.0, 1.0]  # a table stretched up to a floor lamp's proportions
    assert height_over_width(table_points) < TALLEST_TABLE < height_over_width(tall)
    pipe.optional("furniture_segmenter").shapes = {len(tall): table()}  # still taken for a table
    assert pipe.segment(tall).shape.root.label == "chair"
    assert pipe.segmenter.calls == [len(tall)]
    named, _, _ = pipeline(category="table")  # a category the user names is kept
    named.optional("furniture_segmenter").shapes = {len(tall): table()}
    assert named.segment(tall).shape.root.label == "table"
    assert named.segmenter.calls == []


def test_an_analogy_reads_its_images_with_the_encoder_of_the_clouds_category():
    """A table cloud's images go to the table's image encoder (its shapes are tables, so the edit
    transfers); a chair cloud's to the general one; with no encoder of its own, a table's images go
    to the general one too, and a chair pair cannot edit a table."""
    from pipeline_fixtures import LookupImageEncoder

    before, after = table(), table()
    after.root.children[0].children[0].box = after.root.children[0].children[0].box + np.r_[0, 0.1, 0, 0, 0, 0, 0, 0, 0, 0]
    images = [np.full((8, 8, 3), 10, np.uint8), np.full((8, 8, 3), 20, np.uint8)]
    chairs = LookupImageEncoder({10: chair(), 20: chair()})
    pipe, chair_points, table_points = pipeline()
    pipe._components.update({"image_encoder": chairs, "image_encoder:table": LookupImageEncoder({10: before, 20: after})})
    assert pipe.image_encoder_for("table") is not chairs and pipe.image_encoder_for("chair") is chairs
    pipe.analogy(*images, table_points)
    encoded = pipe.editor_for(table()).encoded[0]
    np.testing.assert_allclose(encoded.box_deltas, compute_delta(before, after).box_deltas)
    assert pipe.analogy(*images, chair_points).source.shape.root.label == "chair"
    bare, _, table_points = pipeline()
    bare._components["image_encoder"] = chairs
    with pytest.raises(InputError, match="within one category"):
        bare.analogy(*images, table_points)


def test_from_pretrained_gives_tables_and_cabinets_their_image_encoders_unless_one_is_named():
    from pipeline.edit_pipeline import CATEGORY_IMAGE_ENCODERS

    pipe = EditPipeline.from_pretrained()
    assert set(CATEGORY_IMAGE_ENCODERS) == {"chair", "table", "storage_furniture"}
    assert all(pipe.has(f"image_encoder:{c}") for c in CATEGORY_IMAGE_ENCODERS)
    named = EditPipeline.from_pretrained(image_encoder="table_image_encoder")
    assert not any(named.has(f"image_encoder:{c}") for c in CATEGORY_IMAGE_ENCODERS)


def test_your_own_table_editor_replaces_the_bundled_one_and_is_not_debiased(tmp_path):
    from structedit.model_structedit import StructEdit, StructEditConfig

    StructEdit(StructEditConfig(feature_size=16, hidden_size=16, taxonomy="partnet_table")).save_pretrained(
        tmp_path / "mine.pt")
    pipe = EditPipeline.from_pretrained(editors={"table": str(tmp_path / "mine.pt")})
    mine = pipe.component("editor:table")
    assert mine.config.feature_size == 16 and not mine.debias
    assert EditPipeline.from_pretrained().component("editor:table").debias  # the bundled one, measured
    with pytest.raises(InputError, match="no editor category sofa"):
        EditPipeline.from_pretrained(editors={"sofa": "x.pt"})
