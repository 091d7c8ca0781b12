"""The furniture recogniser: degenerate clouds (a filled volume among them), a one-class distance
fitted on features, its file, and the structure a segmented cloud must have."""
import numpy as np
import pytest
import torch

from segmentation.recogniser import (COMPONENTS, MAX_DIMENSION, FurnitureRecogniser, NotFurnitureError,
                                     OneClassModel, check_furniture, check_structure, degenerate_reason,
                                     distinct_points, local_dimension, seat_span)
from structedit.errors import InputError
from structedit.shape import Part, Shape


def training_features(n=200, dim=48, seed=0):
    rng = np.random.default_rng(seed)
    basis = rng.normal(size=(8, dim))
    return rng.normal(size=(n, 8)) @ basis + 0.05 * rng.normal(size=(n, dim)) + 3.0


def test_degenerate_clouds():
    rng = np.random.default_rng(0)
    assert degenerate_reason(box_surface(500, (1, 2, 3), rng)) is None
    assert "one spot" in degenerate_reason(np.full((300, 3), 2.5))
    assert "distinct" in degenerate_reason(np.repeat(rng.normal(size=(5, 3)), 60, axis=0))
    assert "line" in degenerate_reason(np.outer(rng.normal(size=500), [1, 2, 0.5]) + 1e-6 * rng.normal(size=(500, 3)))
    assert "plane" in degenerate_reason(np.c_[rng.normal(size=(500, 2)), np.zeros(500)] @ np.linalg.qr(rng.normal(size=(3, 3)))[0])
    with pytest.raises(NotFurnitureError, match="--force") as e:
        check_furniture(np.zeros((400, 3)), "c.ply")
    assert isinstance(e.value, InputError) and str(e.value).startswith("c.ply: ")


def test_a_one_class_model_accepts_its_training_kind_and_refuses_others():
    features = training_features()
    model = OneClassModel.fit(features)
    assert model.axes.shape == (48, COMPONENTS)
    scores = model.score(features)
    assert np.median(scores) == pytest.approx(1.0, abs=0.15)  # each distance divided by its training mean
    assert (scores <= model.threshold).mean() >= 0.99
    fresh = training_features(50, seed=0) + 0.01  # the same distribution
    assert (model.score(fresh) <= model.threshold).all()
    assert model.score(np.random.default_rng(1).normal(size=48) * 5)[0] > model.threshold


def box_surface(n, size, rng):
    points = rng.uniform(-0.5, 0.5, (n, 3))
    face = rng.integers(0, 3, n)
    points[np.arange(n), face] = np.sign(points[np.arange(n), face]) * 0.5
    return points * size


CHAIR_PARTS = {"chair_seat": ((1, 0.1, 1), (0, 0.5, 0)), "back_single_surface": ((1, 1, 0.1), (0, 1.0, -0.45)),
               **{f"leg {i}": ((0.08, 0.45, 0.08), (x, 0.225, z))
                  for i, (x, z) in enumerate([(-0.45, -0.45), (-0.45, 0.45), (0.45, -0.45), (0.45, 0.45)])}}


def chair_like(rng, n=3000, parts=CHAIR_PARTS):
    """(N, 3) points on the box surfaces of ``parts`` ({label: (size, centre)}), about n in all, y up,
    and (N,) each point's part (pre-order node of ``labelled_shape(parts)``: 0 is the root)."""
    clouds = [box_surface(n // 3 if "leg" not in label else n // 12, size, rng) + centre
              for label, (size, centre) in parts.items()]
    return np.concatenate(clouds), np.repeat(np.arange(1, len(clouds) + 1), [len(c) for c in clouds])


def labelled_shape(parts=CHAIR_PARTS):
    box = lambda size, centre: np.r_[centre, size, 1, 0, 0, 0].astype(float)
    return Shape(Part("chair", box((1, 1.5, 1), (0, 0.75, 0)),
                      [Part(label.split()[0], box(size, centre)) for label, (size, centre) in parts.items()]))


def test_points_that_fill_a_volume_are_refused_and_surfaces_pass():
    rng = np.random.default_rng(0)
    chair, _ = chair_like(rng, 6000)
    noisy = chair + rng.normal(scale=0.01, size=chair.shape)  # 1% of the chair's size: a scanner's noise
    for surfaces in (chair, noisy, box_surface(4000, (1, 2, 3), rng), chair[::3]):
        assert degenerate_reason(surfaces) is None
    for volume in (rng.uniform(-1, 1, (10000, 3)), rng.normal(size=(3000, 3))):
        assert "fill a volume" in degenerate_reason(volume)
    assert local_dimension(distinct_points(chair)) < 2.5 < MAX_DIMENSION < local_dimension(rng.uniform(size=(5000, 3)))
    assert local_dimension(distinct_points(np.outer(rng.random(2000), [1, 2, 3]))) == pytest.approx(1, abs=0.2)
    twice = np.concatenate([chair, chair])  # duplicated points are counted once
    assert local_dimension(distinct_points(twice)) == pytest.approx(local_dimension(distinct_points(chair)), abs=0.1)


def test_a_bundle_of_one_class_models_is_a_plain_file(tmp_path):
    features = training_features(60)
    model = FurnitureRecogniser.fit(features, "abc")
    far = np.random.default_rng(1).normal(size=48) * 5
    assert model.recognises(features[0]) and not model.recognises(far)
    with pytest.raises(NotFurnitureError, match="not recognised as furniture") as e:
        model.check(far, "x.ply")
    assert str(e.value).startswith("x.ply: ") and "--force" in str(e.value)
    model.save(tmp_path / "r.pt")
    data = torch.load(tmp_path / "r.pt", weights_only=True)  # plain tensors and numbers, no code
    assert data["model_class"] == "FurnitureRecogniser" and data["config"]["segmenter_sha256"] == "abc"
    back = FurnitureRecogniser.from_pretrained(tmp_path / "r.pt")
    assert back.scores(far) == pytest.approx(model.scores(far), rel=1e-4)


def test_the_fitting_command_records_its_provenance(tmp_path, monkeypatch, capsys):
    import segmentation.recogniser as recogniser
    from structedit.info import main as info

    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "train.txt").write_text("a\n")
    monkeypatch.setattr(recogniser, "training_features", lambda *args, **kwargs: training_features(60))
    assert recogniser.main(["--data", str(tmp_path / "data"), "--segmenter", "segmenter",
                            "--out", str(tmp_path / "r.pt"), "--clouds", "60"]) == 0
    provenance = torch.load(tmp_path / "r.pt", weights_only=True)["provenance"]
    assert provenance["data"] == str(tmp_path / "data") and provenance["parent"]["sha256"]
    assert "segmentation.recogniser" in provenance["invocations"][0]["command"]
    capsys.readouterr()
    assert info([str(tmp_path / "r.pt")]) == 0
    assert "no provenance" not in capsys.readouterr().out


@pytest.mark.slow
def test_the_bundled_recogniser_belongs_to_the_bundled_segmenter():
    from segmentation.recogniser import recogniser_for

    assert recogniser_for(None) is not None


@pytest.mark.slow
def test_the_bundled_models_edit_a_chair_and_refuse_a_cube():
    from pipeline import EditPipeline

    rng = np.random.default_rng(0)
    pipe = EditPipeline.from_pretrained()
    chair, _ = chair_like(rng, 4000)
    for cloud in (chair, chair + rng.normal(scale=0.01, size=chair.shape)):
        labels = {p.label for p in pipe.segment(cloud).shape.leaves()}
        assert {"chair_seat", "leg"} <= labels
    with pytest.raises(NotFurnitureError, match="not recognised as furniture"):
        pipe.segment(box_surface(4000, (1, 1, 1), rng))  # a tall seat, one panel or a top alone, as it is routed
    with pytest.raises(NotFurnitureError, match="not recognised as furniture"):
        pipe.segment(box_surface(4000, (3, 0.5, 0.7), rng))


def test_structedit_segment_refusing_a_cube_names_the_up_axis_it_read(tmp_path, capsys):
    """As edit_pointcloud's refusals: a file on another axis is a common cause."""
    from structedit.cli import main

    np.savetxt(tmp_path / "cube.xyz", box_surface(4000, (1, 1, 1), np.random.default_rng(0)))
    assert main(["segment", str(tmp_path / "cube.xyz"), "--out", str(tmp_path / "c.json")]) == 2
    err = capsys.readouterr().err
    assert "not recognised as furniture" in err and "(read with y up: if the file's up axis is another" in err


def test_a_shape_without_seat_or_legs_is_refused():
    rng = np.random.default_rng(0)

    def check(labels, where="the cloud"):
        parts = {label: CHAIR_PARTS[label] for label in labels}
        check_structure(labelled_shape(parts), *chair_like(rng, parts=parts), where)

    check(["chair_seat", "leg 0", "leg 1", "leg 2", "leg 3"])  # a stool
    check(["chair_seat", "back_single_surface"])  # a sofa
    with pytest.raises(NotFurnitureError, match="not a seat with legs or a back") as e:
        check(["chair_seat"], "box.ply")
    assert str(e.value).startswith("box.ply: ")
    with pytest.raises(NotFurnitureError):
        check(["back_single_surface", "leg 0"])


def test_a_seat_as_tall_as_the_shape_is_refused():
    """A solid box segments as one seat with a sliver of back: the seat spans all the height."""
    rng = np.random.default_rng(0)
    parts = {"chair_seat": ((1, 1, 1), (0, 0.5, 0)), "back_single_surface": ((0.1, 0.1, 0.02), (0.4, 0.9, 0.5))}
    points, part = chair_like(rng, parts=parts)
    assert seat_span(labelled_shape(parts), points, part) > 0.95
    with pytest.raises(NotFurnitureError, match=r"seat spans (9[0-9]|100)% of its height") as e:
        check_structure(labelled_shape(parts), points, part, "cube.ply")
    assert str(e.value).startswith("cube.ply: ") and "--force" in str(e.value)
    chair, part = chair_like(rng)
    assert seat_span(labelled_shape(), chair, part) < 0.1  # a slab
    check_structure(labelled_shape(), chair, part)


def test_a_table_needs_a_top_on_a_base_and_a_cabinet_two_kinds_of_part():
    from pipeline_fixtures import labelled_cloud, table

    from structedit.taxonomy import load_taxonomy

    shape = table()
    points, part = labelled_cloud(shape, 3000)
    check_structure(shape, points, part)  # a top board on four legs
    legless = Shape(shape.root.copy(), load_taxonomy("partnet_table"))
    legless.root.children[0].children = legless.root.children[0].children[:1]  # the top alone
    with pytest.raises(NotFurnitureError, match="not a top with a base"):
        check_structure(legless, points[part <= 4], part[part <= 4], "slab.ply")  # nodes 0-4: the top's
    tall_points = points.copy()
    tall_points[part == 4, 1] = np.linspace(points[:, 1].min(), points[:, 1].max(), (part == 4).sum())
    with pytest.raises(NotFurnitureError, match="tabletop spans"):
        check_structure(shape, tall_points, part, "pillar.ply")  # the top's points span the height
    panels = Shape(Part("storage_furniture", np.r_[0, 0, 0, 1, 1, 1, 1, 0, 0, 0.0], [
        Part("cabinet", np.r_[0, 0, 0, 1, 1, 1, 1, 0, 0, 0.0], [
            Part("shelf", np.r_[0, y, 0, 1, 0.02, 1, 1, 0, 0, 0.0]) for y in (-0.4, 0.0, 0.4)])]),
        load_taxonomy("partnet_storage"))
    with pytest.raises(NotFurnitureError, match="one kind of part"):
        check_structure(panels, np.zeros((3, 3)), np.array([2, 3, 4]), "crate.ply")


def test_a_cabinet_needs_a_rectangular_footprint():
    from segmentation.recogniser import empty_corners

    from structedit.taxonomy import load_taxonomy

    rng = np.random.default_rng(0)
    box = rng.uniform(-0.5, 0.5, (4000, 3))
    box[np.arange(4000), rng.integers(3, size=4000)] = rng.choice([-0.5, 0.5], 4000)  # on the faces of a cube
    angle, height = rng.uniform(0, 2 * np.pi, 4000), rng.uniform(-0.5, 0.5, 4000)
    bottle = np.c_[0.4 * np.cos(angle), height, 0.4 * np.sin(angle)]  # a cylinder's side, y up
    turn = np.array([[np.cos(0.5), 0, np.sin(0.5)], [0, 1, 0], [-np.sin(0.5), 0, np.cos(0.5)]])  # about y
    assert empty_corners(box) == empty_corners(box @ turn.T) == 0
    assert empty_corners(bottle) == 4
    cut = box[box[:, 0] + box[:, 2] < 0.6]  # one corner cut off, as a scan that missed it
    assert empty_corners(cut) <= 2
    cabinet = Shape(Part("storage_furniture", np.r_[0, 0, 0, 1, 1, 1, 1, 0, 0, 0.0], [
        Part("cabinet", np.r_[0, 0, 0, 1, 1, 1, 1, 0, 0, 0.0], [
            Part("cabinet_frame", np.r_[0, 0, 0, 1, 1, 1, 1, 0, 0, 0.0], [
                Part("top_panel", np.r_[0, 0.5, 0, 1, 0.02, 1, 1, 0, 0, 0.0]),
                Part("vertical_side_panel", np.r_[0.5, 0, 0, 0.02, 1, 1, 1, 0, 0, 0.0])])])]),
        load_taxonomy("partnet_storage"))
    part = np.where(np.arange(4000) % 2 == 0, 3, 4)
    check_structure(cabinet, box, part)
    with pytest.raises(NotFurnitureError, match="4 of the 4 corners of its footprint are empty"):
        check_structure(cabinet, bottle, part, "bottle.ply")


def test_a_recogniser_beside_your_own_segmenter_weights_is_found(tmp_path):
    """A segmenter you trained, and the recogniser `python -m segmentation.recogniser --out` fitted
    to it in the same folder: edit_pointcloud and segment find it by the weights' sha256."""
    from segmentation.recogniser import recogniser_for, weights_digest

    weights = tmp_path / "run" / "segmenter.pt"
    weights.parent.mkdir()
    weights.write_bytes(b"a segmenter of yours")
    other = FurnitureRecogniser.fit(training_features(60), "not these weights")
    other.save(tmp_path / "run" / "old_recogniser.pt")
    with pytest.warns(UserWarning, match="no recogniser was fitted to these segmenter weights"):
        assert recogniser_for(weights) is None
    mine = FurnitureRecogniser.fit(training_features(60), weights_digest(weights))
    mine.save(tmp_path / "run" / "recogniser.pt")
    found = recogniser_for(weights)
    assert found is not None and found.segmenter_sha256 == weights_digest(weights)
    (tmp_path / "run" / "a_recogniser.pt").write_text("notes, not a model")  # sorted first
    with pytest.warns(UserWarning, match="a_recogniser.pt passed over"):
        assert recogniser_for(weights).segmenter_sha256 == weights_digest(weights)
