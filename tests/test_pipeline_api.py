"""EditPipeline with tiny or stand-in components: numbered steps, frames, inputs, large clouds."""
import hashlib
import warnings

import numpy as np
import pytest

from pipeline import EditPipeline, PointCloud, PointCloudError, write_cloud
from pipeline.frame import Frame
from structedit.delta import DELETE, compute_delta
from structedit.shape import shapes_equal

from pipeline_fixtures import (DeltaEditor, LookupImageEncoder, OracleSegmenter, chair, identity_delta,
                               labelled_cloud, leaf, tiny_editor)

LEG, SEAT = 3, 1


def input_cloud(n=2000, seed=0, scale=3.0, shift=(5.0, -1.0, 2.0)):
    """A chair cloud in its own (non-unit) frame, and the chair in that frame."""
    shape = chair()
    points, part = labelled_cloud(shape, n, seed)
    frame = Frame(np.asarray(shift), scale)
    return frame.from_unit(points), frame.shape_from_unit(shape), part


def test_generate_matches_structedit_generate_and_is_seeded():
    points, shape, _ = input_cloud()
    editor = tiny_editor()
    bare = EditPipeline(OracleSegmenter((shape, points)), editor, contact=False, pool=1)  # raw samples, no contact step
    plain = bare.generate(points, n=2, seed=4)
    for mine, theirs in zip(plain.shapes, editor.generate(plain.source_shape, 2, seed=4)):
        assert shapes_equal(mine.root, theirs.root, atol=1e-9)
    pipe = EditPipeline(OracleSegmenter((shape, points)), editor)
    result = pipe.generate(points, n=2, seed=4)
    assert len(result.clouds) == len(result.shapes) == len(result.summaries) == len(result.contacts) == 2
    again = pipe(points, n=2, seed=4)
    for a, b in zip(result.clouds, again.clouds):
        np.testing.assert_array_equal(a.points, b.points)
    other = pipe.generate(points, n=2, seed=5)
    assert any(len(a) != len(b) or not np.allclose(a.points, b.points) for a, b in zip(result.clouds, other.clouds))
    numpy_seed = pipe.generate(points, n=np.int64(2), seed=np.int64(4))  # numpy integers are integers
    for a, b in zip(result.clouds, numpy_seed.clouds):
        np.testing.assert_array_equal(a.points, b.points)


@pytest.mark.parametrize("kwargs, match", [({"n": -1}, "at least 1, got -1"), ({"n": True}, "got True"),
                                           ({"n": 2.5}, "got 2.5"), ({"seed": -1}, "a seed is an integer"),
                                           ({"seed": 1.5}, "got 1.5")])
def test_bad_counts_and_seeds_from_python_are_input_errors(kwargs, match):
    from structedit.errors import InputError

    points, shape, _ = input_cloud()
    pipe = EditPipeline(OracleSegmenter((shape, points)), tiny_editor())
    with pytest.raises(InputError, match=match):
        pipe.generate(points, **{"n": 2, **kwargs})


@pytest.mark.parametrize("pool", [0, 2.5, "4", None])
def test_a_pool_that_is_no_whole_number_is_an_input_error(pool):
    from structedit.errors import InputError

    with pytest.raises(InputError, match="the proposal pool is a whole number"):
        EditPipeline(None, None, pool=pool)


def test_edits_are_exact_in_the_input_frame():
    points, shape, part = input_cloud()
    delta = identity_delta(chair())
    delta.box_deltas[LEG, :3] = [0.1, 0.0, 0.0]  # in the unit frame
    delta.types[7:] = DELETE  # the back
    pipe = EditPipeline(OracleSegmenter((shape, points)), DeltaEditor(delta), contact=False)
    result = pipe.generate(points, n=1)
    out = result.clouds[0]
    frame = result.frame
    found = result.source.point_part
    assert (found == part).mean() > 0.95  # the oracle is unsure only where two boxes touch
    kept = found < 7
    shift = np.where((found == LEG)[:, None], [0.1 * frame.scale, 0, 0], 0.0)
    np.testing.assert_allclose(out.points, (points + shift)[kept], atol=1e-9)
    s = result.summaries[0]
    assert (s.parts_moved, s.parts_deleted, s.points_deleted, s.points_out) == (1, 1, (~kept).sum(), kept.sum())


def test_an_edit_that_shortens_every_leg_stands_on_the_sources_floor():
    """The legs 0.2 shorter at their feet, the seat kept: with the contact step the whole edit comes
    down onto the source's floor (``on_the_floor``); without it, it hangs."""
    points, shape, part = input_cloud()
    delta = identity_delta(chair())
    for leg in range(LEG, LEG + 4):
        delta.box_deltas[leg, 1], delta.box_deltas[leg, 4] = 0.1, -0.2
    floors = {}
    for contact in (True, False):
        pipe = EditPipeline(OracleSegmenter((shape, points)), DeltaEditor(delta), contact=contact)
        result = pipe.generate(points, n=1)
        floors[contact] = result.clouds[0].points[:, 1].min() - points[:, 1].min()
        if contact:
            assert result.contacts[0].lowered == pytest.approx(0.2, abs=0.02)
    scale = EditPipeline(OracleSegmenter((shape, points)), DeltaEditor(delta)).segment(points).frame.scale
    assert abs(floors[True]) < 0.01 * scale and floors[False] == pytest.approx(0.2 * scale, rel=0.1)


def test_paths_arrays_and_clouds_give_the_same_edits_and_the_file_is_untouched(tmp_path):
    points, shape, _ = input_cloud()
    path = tmp_path / "c.ply"
    write_cloud(PointCloud(points), path)
    before = hashlib.sha256(path.read_bytes()).hexdigest()
    loaded = PointCloud(np.asarray(PointCloud(points).points, dtype=np.float32))  # as stored in the file
    pipe = EditPipeline(OracleSegmenter((shape, points)), tiny_editor())
    a = pipe.generate(path, n=2)
    b = pipe.generate(loaded.points, n=2)
    c = pipe.generate(loaded, n=2)
    for x, y, z in zip(a.clouds, b.clouds, c.clouds):
        np.testing.assert_array_equal(x.points, y.points)
        np.testing.assert_array_equal(x.points, z.points)
    assert a.clouds[0].format.kind == "ply"
    assert hashlib.sha256(path.read_bytes()).hexdigest() == before


def test_transfer_encodes_a_to_b_and_decodes_on_c():
    pa, sa, _ = input_cloud(1500, seed=1)
    pb_shape = chair()
    pb_shape.root.children[1].children.append(leaf("bar_stretcher", (0, -0.4, 0), (0.5, 0.04, 0.04)))
    pb, _ = labelled_cloud(pb_shape, 1600, seed=2)
    pc, sc, _ = input_cloud(1700, seed=3, scale=0.5, shift=(0, 0, 0))
    delta = identity_delta(chair())
    delta.added.append((2, leaf("bar_stretcher", (0, -0.4, 0), (0.5, 0.04, 0.04))))
    editor = DeltaEditor(delta)
    seg = OracleSegmenter((sa, pa), (pb_shape, pb), (sc, pc))
    result = EditPipeline(seg, editor).transfer(pa, pb, pc)
    assert sorted(seg.calls) == [1500, 1600, 1700]
    encoded = editor.encoded[0]
    assert len(encoded.added) == 1 and encoded.added[0][1].label == "bar_stretcher"
    assert len(result.clouds) == 1 and result.summaries[0].parts_added == 1
    assert result.summaries[0].points_in == 1700


def test_an_example_pair_that_changes_nothing_transfers_nothing():
    pa, sa, _ = input_cloud(1500, seed=1)
    pc, sc, _ = input_cloud(1700, seed=3)
    moved = identity_delta(chair())
    moved.box_deltas[1, :3] = [0, 0.2, 0]  # what the editor would decode: not the example's edit
    editor = DeltaEditor(moved)
    result = EditPipeline(OracleSegmenter((sa, pa), (sa, pa), (sc, pc)), editor).transfer(pa, pa, pc)
    assert not editor.encoded  # the editor is not asked
    summary = result.summaries[0]
    assert (summary.parts_moved, summary.parts_scaled, summary.parts_added, summary.parts_deleted) == (0, 0, 0, 0)
    np.testing.assert_allclose(result.clouds[0].points, pc, atol=1e-9)


def test_analogy_predicts_shapes_from_images():
    points, shape, _ = input_cloud()
    before, after = chair(), chair()
    after.root.children[0].box = after.root.children[0].box + np.r_[0, 0.1, 0, 0, 0, 0, 0, 0, 0, 0]
    images = [np.full((8, 8, 3), 10, np.uint8), np.full((8, 8, 3), 20, np.uint8)]
    editor = DeltaEditor(identity_delta(chair()))
    pipe = EditPipeline(OracleSegmenter((shape, points)), editor, LookupImageEncoder({10: before, 20: after}))
    result = pipe.analogy(images[0], images[1], points)
    expect = compute_delta(before, after)
    np.testing.assert_allclose(editor.encoded[0].box_deltas, expect.box_deltas)
    assert len(result.clouds) == 1


def test_missing_image_encoder_is_a_clear_error():
    points, shape, _ = input_cloud()
    pipe = EditPipeline(OracleSegmenter((shape, points)), tiny_editor())
    with pytest.raises(ValueError, match="no image encoder"):
        pipe.analogy(np.zeros((8, 8, 3)), np.zeros((8, 8, 3)), points)


def test_large_cloud_is_segmented_from_a_subsample_and_every_point_is_edited():
    points, shape, part = input_cloud(3000)
    delta = identity_delta(chair())
    delta.box_deltas[SEAT, :3] = [0, 0.05, 0]
    seg = OracleSegmenter((shape, points))
    seg.shapes[500] = seg.shapes[3000]
    pipe = EditPipeline(seg, DeltaEditor(delta), max_segment_points=500, contact=False)
    with pytest.warns(UserWarning, match="segmenting a random subset of 500"):
        result = pipe.generate(points, n=1)
    assert seg.calls == [500]
    assert result.source.subsampled and len(result.clouds[0]) == 3000
    assert (result.source.point_part == part).mean() > 0.95


def test_repeated_points_are_no_subsample(recwarn):
    """3,000 points, one of them written twice: all 3,000 distinct ones are segmented, no warning."""
    points, shape, part = input_cloud(3000)
    seg = OracleSegmenter((shape, points))
    pipe = EditPipeline(seg, DeltaEditor(identity_delta(chair())), contact=False)
    source = pipe.segment(np.vstack([points, points[:1]]))
    assert seg.calls == [3000] and not source.subsampled
    assert not [w for w in recwarn if "subset" in str(w.message)]

def test_unlabelled_points_are_assigned_to_the_nearest_part():
    points, shape, part = input_cloud()
    pipe = EditPipeline(OracleSegmenter((shape, points), unlabelled=50), DeltaEditor(identity_delta(chair())))
    result = pipe.generate(points, n=1)
    assert (result.source.point_part >= 0).all() and len(result.clouds[0]) == len(points)
    np.testing.assert_allclose(result.clouds[0].points, points, atol=1e-9)


@pytest.mark.parametrize("array,match", [
    (np.zeros((100, 3)), "only 100 points"),
    (np.zeros((0, 3)), "no points"),
    (np.zeros((500, 2)), r"\(N, 3\)"),
    (np.full((500, 3), np.inf), "NaN or infinite"),
])
def test_bad_arrays_are_rejected_before_segmentation(array, match):
    seg = OracleSegmenter((chair(), np.random.default_rng(0).normal(size=(500, 3))))
    with pytest.raises(PointCloudError, match=match):
        EditPipeline(seg, tiny_editor()).generate(array)
    assert seg.calls == []


def test_points_without_coordinates_are_left_out_with_a_warning():
    points, shape, part = input_cloud()
    holes = points.copy()
    holes[::50] = np.nan  # a scanner's missing returns
    holes[1] = [np.inf, 0, 0]
    pipe = EditPipeline(OracleSegmenter((shape, points[np.isfinite(holes).all(axis=1)])),
                        DeltaEditor(identity_delta(chair())))
    with pytest.warns(UserWarning, match=f"left out {len(points[::50]) + 1} points with NaN or infinite"):
        result = pipe.generate(holes, n=1)
    assert len(result.clouds[0]) == np.isfinite(holes).all(axis=1).sum()


def test_from_pretrained_loads_lazily():
    loaded = []
    pipe = EditPipeline(loaders={"segmenter": lambda: loaded.append("s") or "S",
                                 "editor": lambda: loaded.append("e") or "E"})
    assert loaded == []
    assert pipe.editor == "E" and pipe.editor == "E" and loaded == ["e"]
    pipe.load()
    assert loaded == ["e", "s"]
    with pytest.raises(ValueError, match="no image encoder"):
        pipe.load("image_encoder")


def test_tiny_real_components_end_to_end():
    from pipeline_fixtures import tiny_segmenter

    points, _, _ = input_cloud(1000)
    pipe = EditPipeline(tiny_segmenter(), tiny_editor(), force=True)  # untrained: its parts have no seat or legs
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # untrained: the added parts may be thinned
        result = pipe.generate(points, n=2, seed=0)
        moved = pipe.transfer(points, points * 1.01, points, seed=0)
    assert len(result.source.point_part) == 1000 and (result.source.point_part >= 0).all()
    for r in (result, moved):
        for cloud, s in zip(r.clouds, r.summaries):
            assert len(cloud) == s.points_kept + s.points_added and np.isfinite(cloud.points).all()


class TurnedOracle:
    """A segmenter stand-in that knows the cloud's yaw: it reports ``yaw`` and the chair in the
    frame of the points it is given (the upright cloud, turned by minus the yaw)."""

    def __init__(self, unit_shape, yaw):
        self.unit_shape, self.yaw = unit_shape, yaw

    def segment(self, points, seed=0, yaw=None):
        from types import SimpleNamespace

        from pipeline.backproject import nearest_leaf

        shape = Frame.fit(points, "y", self.yaw).shape_from_unit(self.unit_shape)
        part = nearest_leaf(shape, points)
        return SimpleNamespace(shape=shape, point_part=part, yaw=self.yaw, yaw_scores=np.arange(4.0))


def test_any_up_axis_and_yaw_edit_in_the_upright_frame_and_map_back():
    from segmentation.orientation import up_matrix, yaw_matrix

    points, shape, part = input_cloud()
    unit_shape = Frame.fit(points).shape_to_unit(shape)
    turn = yaw_matrix(0.7) @ up_matrix("z")
    given = points @ turn  # the chair lying with z up, turned about it
    delta = identity_delta(chair())
    delta.box_deltas[LEG, :3] = [0.1, 0.0, 0.0]  # in the upright unit frame
    pipe = EditPipeline(TurnedOracle(unit_shape, 0.7), DeltaEditor(delta), up="z", contact=False)
    result = pipe.generate(given, n=1)
    frame = result.frame
    assert frame.up == "z" and frame.yaw == pytest.approx(0.7)
    assert frame.to_dict()["up"] == "z" and result.source.yaw_scores.tolist() == [0, 1, 2, 3]
    np.testing.assert_allclose(np.stack([p.box for p in result.source_shape.leaves()]),
                               np.stack([p.box for p in unit_shape.leaves()]), atol=1e-6)
    found = result.source.point_part
    assert (found == part).mean() > 0.95
    shift = np.where((found == LEG)[:, None], np.array([0.1 * frame.scale, 0, 0]) @ turn, 0.0)
    np.testing.assert_allclose(result.clouds[0].points, given + shift, atol=1e-9)  # back in the input's frame


def test_degenerate_clouds_are_refused_unless_forced():
    from segmentation.recogniser import NotFurnitureError

    points, shape, _ = input_cloud()
    pipe = EditPipeline(OracleSegmenter((shape, points)), DeltaEditor(identity_delta(chair())))
    rng = np.random.default_rng(0)
    line = np.outer(rng.random(400), [1.0, 2.0, 3.0])
    plane = np.c_[rng.random(400), rng.random(400), np.zeros(400)]
    for cloud, reason in ((np.ones((400, 3)), "one spot"), (line, "line"), (plane, "plane"),
                          (np.repeat(points[:10], 40, axis=0), "only 10 distinct points")):
        with pytest.raises(NotFurnitureError, match=reason):
            pipe.generate(cloud, n=1)
    pipe.force = True
    assert len(pipe.generate(plane, n=1).clouds) == 1


def test_a_cloud_refused_at_a_named_up_axis_says_how_to_name_or_find_another():
    from segmentation.recogniser import NotFurnitureError
    from structedit.shape import Part, Shape

    points, shape, _ = input_cloud()
    seat_only = Shape(Part("chair", shape.root.box.copy(), [shape.root.children[0].copy()]))
    pipe = EditPipeline(OracleSegmenter((seat_only, points)), DeltaEditor(identity_delta(chair())), up="z")
    with pytest.raises(NotFurnitureError, match=r"read with z up: .*--up auto finds it") as refused:
        pipe.segment(points)
    assert "\n" not in str(refused.value)


def test_an_editor_of_another_vocabulary_than_the_segmenter_is_refused_in_one_line():
    from structedit.errors import InputError
    from structedit.taxonomy import load_taxonomy

    points, shape, _ = input_cloud()
    editor = DeltaEditor(identity_delta(chair()))
    editor.taxonomy = load_taxonomy("partnet_chair")  # trained on PartNet's chairs; the segmenter speaks "synthetic"
    with pytest.raises(InputError, match="speaks the partnet_chair vocabulary") as refused:
        EditPipeline(OracleSegmenter((shape, points)), editor).generate(points, n=1)
    assert "\n" not in str(refused.value)


def test_the_files_point_order_changes_neither_the_parts_nor_the_edits():
    class FirstPointsElsewhere(OracleSegmenter):
        """The oracle, but the first 40 points it is given go to the first leaf: what it makes of a
        cloud depends on the order of its points, as a network that subsamples them does."""

        def segment(self, points, seed=0, yaw=None, category=None):
            result = super().segment(points, seed, yaw, category)
            result.point_part[:40] = result.shape.parts().index(result.shape.leaves()[0])
            return result

    points, shape, _ = input_cloud(1500)
    order = np.random.default_rng(3).permutation(len(points))
    delta = identity_delta(chair())
    delta.box_deltas[1, 4] = 0.05
    pipe = EditPipeline(FirstPointsElsewhere((shape, points)), DeltaEditor(delta))
    a, b = pipe.generate(points, n=1, seed=0), pipe.generate(points[order], n=1, seed=0)
    np.testing.assert_array_equal(b.source.point_part, a.source.point_part[order])
    assert a.summaries[0].to_dict() == b.summaries[0].to_dict()


@pytest.mark.parametrize("device", ["tpu0", "cuda:99"])
def test_a_device_this_machine_lacks_is_an_input_error_and_nothing_moves(device):
    import torch

    from structedit.errors import InputError

    points, shape, _ = input_cloud()
    editor = tiny_editor()
    pipe = EditPipeline(OracleSegmenter((shape, points)), editor).to("cpu")
    with pytest.raises(InputError, match=f"device '{device}'"):
        pipe.to(device)
    assert pipe.device == torch.device("cpu") and next(editor.parameters()).device.type == "cpu"
    pipe.generate(points, n=1)  # still works where it was


def test_a_tensor_is_read_and_a_ragged_list_or_a_mesh_object_is_an_input_error():
    import torch
    import trimesh

    from structedit.errors import InputError

    points, shape, _ = input_cloud()
    pipe = EditPipeline(OracleSegmenter((shape, points)), tiny_editor())
    tensor = torch.tensor(points, requires_grad=True)
    np.testing.assert_array_equal(pipe.read(tensor).points, points)
    with pytest.raises(InputError, match="not an \\(N, 3\\) array of points"):
        pipe.read([[0.0, 0.0, 0.0], [1.0, 2.0]])
    with pytest.raises(InputError, match="a mesh object; pass its file's path"):
        pipe.read(trimesh.creation.box())


def test_storage_and_cabinet_name_the_storage_furniture_category():
    assert EditPipeline(None, None, category="storage").category == "storage_furniture"
    assert EditPipeline(None, None, category="cabinet").category == "storage_furniture"
    assert EditPipeline(None, None, category="table").category == "table"


def test_weights_that_do_not_exist_fail_in_from_pretrained():
    with pytest.raises(FileNotFoundError, match="no editor weights nope"):
        EditPipeline.from_pretrained(editor="nope")
    with pytest.raises(FileNotFoundError, match="nonexistent.pt"):
        EditPipeline.from_pretrained(editors={"table": "/nonexistent.pt"})
    with pytest.raises(FileNotFoundError, match="no segmenter weights missing"):
        EditPipeline.from_pretrained(segmenter="missing")


def test_an_array_cloud_keeps_its_float_type_in_the_written_edits(tmp_path):
    from pipeline import read_cloud, write_cloud

    points, shape, _ = input_cloud()
    pipe = EditPipeline(OracleSegmenter((shape, points)), tiny_editor())
    edit = pipe.generate(points.astype(np.float64), n=1).clouds[0]
    write_cloud(edit, tmp_path / "e.npy")
    np.testing.assert_array_equal(read_cloud(tmp_path / "e.npy").points, edit.points)  # float64, not rounded
    single = pipe.read(points.astype(np.float32))
    assert single.format.point_dtype == "float32"
