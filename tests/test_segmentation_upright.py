"""The upright model (``--up auto``): height features that ignore scale, position and yaw, a fit that
learns which way is up, its checkpoint round trip, the bundled model on furniture built here (it
fails with random weights), and the pipeline and CLI reading the axis they found."""
import numpy as np
import pytest

from segmentation.clouds import normalize_points
from segmentation.orientation import UP_AXES, opposite_axis, up_matrix, yaw_matrix
from segmentation.upright import (DOUBT_SCORE, UprightModel, candidate_features, convention_prior, find_up,
                                  fit_upright, floor_masks, height_features, ranking_pairs, up_doubt)
from structedit.errors import InputError

from pipeline_fixtures import chair, labelled_cloud, table


class EvenSegmenter:
    """A stand-in whose certainty and categories are the same for every turn: the geometry alone has to tell."""

    from segmentation.label_space import SYNTHETIC as label_space

    def search_yaw(self, points, seed=0):
        sems = np.full((64, len(self.label_space.classes) + 1), 1 / (len(self.label_space.classes) + 1))
        return 0.0, np.array([0.5, np.nan, 0.5, np.nan]), sems


def stool_cloud(rng: np.random.Generator, n: int = 2000) -> np.ndarray:
    """A seat slab on three to five thin legs, y up, random proportions: (n, 3)."""
    from structedit.box import sample_box_surfaces

    w, h, legs = rng.uniform(0.5, 1.0), rng.uniform(0.5, 1.2), int(rng.integers(3, 6))
    boxes = [[0, h, 0, w, 0.06, w * rng.uniform(0.7, 1.0), 1, 0, 0, 0]]
    for k in range(legs):
        a = 2 * np.pi * k / legs
        boxes.append([0.4 * w * np.cos(a), h / 2, 0.4 * w * np.sin(a), 0.05, h, 0.05, 1, 0, 0, 0])
    return sample_box_surfaces(np.array(boxes, dtype=np.float64), n, int(rng.integers(1 << 30)))[0]


def stood(points: np.ndarray, axis: str) -> np.ndarray:
    """A y-up cloud as a file whose up axis is ``axis`` holds it."""
    return points @ up_matrix(axis)


def test_height_features_ignore_scale_position_and_the_turn_about_up():
    points = stool_cloud(np.random.default_rng(0), 6000)
    f = height_features(points, seed=3)
    assert f.ndim == 1 and np.isfinite(f).all()
    assert np.allclose(height_features(points * 2.5 + 7.0, seed=3), f)
    assert np.allclose(height_features(points @ yaw_matrix(0.7).T, seed=3), f, atol=0.02)
    assert not np.allclose(height_features(points * np.array([1, -1, 1]), seed=3), f, atol=0.02)  # upside down


def test_a_fitted_upright_model_finds_the_up_axis_of_held_out_clouds(tmp_path):
    segmenter = EvenSegmenter()

    def features(count, seed):
        rng = np.random.default_rng(seed)
        rows = []
        for i in range(count):
            true = int(rng.integers(len(UP_AXES)))
            rows.append((candidate_features(stood(stool_cloud(rng), UP_AXES[true]), segmenter, i), true))
        return rows

    weights, scale, C, accuracy = fit_upright(features(30, 1), seed=0)
    assert accuracy >= 0.8 and C > 0 and weights.shape == scale.shape
    model = UprightModel(weights, scale, "abc")
    model.save(tmp_path / "up.pt")
    loaded = UprightModel.from_pretrained(tmp_path / "up.pt")
    assert np.array_equal(loaded.weights, weights) and loaded.segmenter_sha256 == "abc"
    assert np.array_equal(loaded.log_prior, np.zeros(len(UP_AXES)))
    held_out = features(18, 2)
    assert np.mean([loaded.scores(f).argmax() == true for f, true in held_out]) >= 0.8
    wrong = UprightModel(-weights, scale)  # a model that learnt the opposite
    assert np.mean([wrong.scores(f).argmax() == true for f, true in held_out]) <= 0.2
    scores = loaded.scores(held_out[0][0])
    assert scores.shape == (len(UP_AXES),) and np.isclose(scores.sum(), 1)


def test_the_convention_prior_favours_y_and_z_and_decides_what_the_features_cannot(tmp_path):
    prior = np.exp(convention_prior(0.8))
    assert np.isclose(prior.sum(), 1) and np.allclose(prior[[UP_AXES.index("y"), UP_AXES.index("z")]], 0.4)
    assert np.allclose(np.exp(convention_prior(1 / 3)), 1 / 6)
    with pytest.raises(InputError, match="between 0 and 1"):
        convention_prior(1.0)
    features = np.zeros((len(UP_AXES), 3))
    features[[UP_AXES.index("z"), UP_AXES.index("-z")], 0] = 0.1, 0.6  # the features lean to the z axis, a little to -z ...
    model = UprightModel(np.array([1.0, 0.0, 0.0]), np.ones(3), "", convention_prior(0.8))
    model.save(tmp_path / "up.pt")
    loaded = UprightModel.from_pretrained(tmp_path / "up.pt")
    assert UP_AXES[loaded.scores(features).argmax()] == "z"  # ... the prior says files come z up, not -z
    features[UP_AXES.index("-z"), 0] = 5.0  # a clear lean is not overruled
    assert UP_AXES[loaded.scores(features).argmax()] == "-z"


def floor_disc(points: np.ndarray, rng: np.random.Generator, n: int = 1500) -> np.ndarray:
    """A flat disc (n, 3) under a y-up cloud, reaching well beyond its footprint: a scan's floor."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    radius, angle = 0.7 * np.hypot(*(hi - lo)[[0, 2]]) * np.sqrt(rng.random(n)), rng.uniform(0, 2 * np.pi, n)
    centre = (lo + hi) / 2
    return np.stack([centre[0] + radius * np.cos(angle), np.full(n, lo[1]), centre[2] + radius * np.sin(angle)], axis=1)


def test_a_floor_under_the_cloud_decides_between_y_and_z_up():
    rng = np.random.default_rng(5)
    points = stool_cloud(rng, 3000)
    floored = np.concatenate([points, floor_disc(points, rng)])
    width = candidate_features(points, EvenSegmenter()).shape[1]
    prior_only = UprightModel(np.zeros(width), np.ones(width), "", convention_prior(0.8))  # it says y or z, whatever the cloud
    for axis in UP_AXES:
        assert not any(m.any() for m in floor_masks(stood(points, axis)).values())  # legs' feet are no floor
        assert [m.any() for m in floor_masks(stood(floored, axis)).values()] == [a == axis for a in UP_AXES]
        found, scores = find_up(stood(floored, axis), EvenSegmenter(), prior_only)
        model_axis = max(scores, key=scores.get)  # the model's scores, as it gave them: y or z, whichever the cloud
        assert model_axis in ("y", "z")
        assert found == (axis if axis in ("y", "z") else model_axis)  # a floor decides between the conventions only
    assert find_up(stood(points, "z"), EvenSegmenter(), prior_only)[0] == model_axis  # no floor: the model decides


def test_each_candidate_is_judged_without_the_floor_found_under_it_or_over_it():
    rng = np.random.default_rng(6)
    points = stool_cloud(rng, 3000)
    floored = np.concatenate([points, floor_disc(points, rng)])
    geometry = len(height_features(points))
    upright, upside_down = (normalize_points(points * np.array(s))[0] for s in ((1, 1, 1), (1, -1, -1)))  # no floor
    for axis in ("y", "-x", "z"):
        features = candidate_features(stood(floored, axis), EvenSegmenter())
        flipped = opposite_axis(axis)
        assert np.allclose(features[UP_AXES.index(axis)][:geometry], height_features(upright), atol=0.05)  # on its floor
        assert np.allclose(features[UP_AXES.index(flipped)][:geometry], height_features(upside_down), atol=0.05)  # under it


def test_ranking_pairs_hold_every_wrong_candidate_both_ways_round():
    f = np.arange(12, dtype=float).reshape(6, 2)
    X, y = ranking_pairs([(f, 2)])
    assert X.shape == (10, 2) and y.tolist() == [1] * 5 + [0] * 5
    assert np.allclose(X[:5], f[2] - np.delete(f, 2, axis=0)) and np.allclose(X[5:], -X[:5])


@pytest.fixture(scope="module")
def bundled():
    from segmentation import PartSegmenter
    from segmentation.upright import upright_model_for

    model = upright_model_for("furniture_segmenter")
    assert model is not None, "no bundled upright model fitted to the bundled furniture segmenter"
    return PartSegmenter.from_pretrained("furniture_segmenter"), model


def found_share(segmenter, model) -> float:
    """The share of a table and a chair built here, each stood on all six axes, whose axis is found."""
    right = []
    for k, shape in enumerate((table(), chair())):
        points, _ = labelled_cloud(shape, 3000, k)
        for axis in UP_AXES:
            right.append(find_up(stood(points, axis), segmenter, model, seed=0)[0] == axis)
    return float(np.mean(right))


@pytest.mark.slow
def test_the_bundled_upright_model_finds_the_up_axis_of_furniture(bundled):
    assert found_share(*bundled) >= 0.75


@pytest.mark.slow
def test_the_up_axis_check_fails_for_random_weights(bundled):
    segmenter, model = bundled
    rng = np.random.default_rng(0)
    shares = [found_share(segmenter, UprightModel(rng.normal(size=model.weights.shape), model.scale, "", model.log_prior))
              for _ in range(2)]
    assert max(shares) < 0.75


@pytest.mark.slow
def test_the_pipeline_finds_a_z_up_table_and_says_so(tmp_path):
    import json

    from pipeline import EditPipeline
    from pipeline.cli import edit_main
    from segmentation.point_io import PointCloud, write_cloud
    from structedit.cli_util import run_cli

    points, _ = labelled_cloud(table(), 3000, 0)
    write_cloud(PointCloud(stood(points, "z")), tmp_path / "table.ply")
    out = tmp_path / "out"
    assert run_cli("edit_pointcloud", edit_main, [str(tmp_path / "table.ply"), "--up", "auto", "-n", "1",
                                                  "--out", str(out), "--no-preview"]) == 0
    summary = json.loads((out / "table_summary.json").read_text())
    assert summary["frame"]["up"] == "z" and summary["category"] == "table"
    assert max(summary["up_scores"], key=summary["up_scores"].get) == "z"
    chair_only = EditPipeline.from_pretrained(furniture_segmenter=None, up="auto")
    with pytest.raises(InputError, match="name the axis"):
        chair_only.segment(points)


def test_a_named_axis_is_doubted_only_when_the_model_all_but_rules_it_out():
    scores = {axis: 0.0 for axis in UP_AXES}
    assert up_doubt("y", "y", {**scores, "y": 1.0}) is None
    assert up_doubt("y", "z", {**scores, "z": 0.5, "y": DOUBT_SCORE + 0.01}) is None  # y still possible
    doubt = up_doubt("y", "z", {**scores, "z": 0.6, "-x": 0.4 - DOUBT_SCORE, "y": DOUBT_SCORE})
    assert doubt is not None and "looks z-up" in doubt and "--up z" in doubt and "\n" not in doubt


@pytest.mark.slow
def test_edit_pointcloud_warns_when_a_file_read_with_y_up_looks_z_up_and_keeps_the_named_axis(tmp_path, capsys):
    import json

    from pipeline.cli import edit_main
    from segmentation.point_io import PointCloud, write_cloud
    from structedit.cli_util import run_cli

    points, _ = labelled_cloud(table(), 3000, 0)
    summaries = {}
    for axis in ("y", "z"):
        write_cloud(PointCloud(stood(points, axis)), tmp_path / f"{axis}.ply")
        out = tmp_path / f"out_{axis}"
        assert run_cli("edit_pointcloud", edit_main, [str(tmp_path / f"{axis}.ply"), "-n", "1", "--out", str(out),
                                                      "--no-preview", "--force"]) == 0
        summaries[axis] = json.loads((out / f"{axis}_summary.json").read_text()), capsys.readouterr().err
    (y_summary, y_err), (z_summary, z_err) = summaries["y"], summaries["z"]
    assert y_summary["up_doubt"] is None and "looks" not in y_err
    assert "z.ply: read with y up, the cloud looks z-up" in z_err and "--up z" in z_err
    assert z_summary["up_doubt"] and z_summary["frame"]["up"] == "y"  # warned, not overruled


@pytest.mark.slow
def test_structedit_segment_finds_the_axis_and_writes_parts_in_the_files_frame(tmp_path, capsys):
    from segmentation.cli import main
    from structedit.partnet_io import load_shape

    points, _ = labelled_cloud(table(), 3000, 1)
    np.save(tmp_path / "x.npy", stood(points, "-x"))
    assert main([str(tmp_path / "x.npy"), "--up", "auto", "--out", str(tmp_path / "x.json")]) == 0
    assert "up -x (found)" in capsys.readouterr().out
    shape = load_shape(tmp_path / "x.json")
    board = next(p for p in shape.leaves() if p.label == "board")
    legs = [p for p in shape.leaves() if p.label == "leg"]
    assert shape.root.label == "table" and len(legs) >= 3
    assert all(board.box[0] < leg.box[0] for leg in legs)  # the top lies towards -x in the file's frame


def test_the_fitting_command_never_overwrites_the_segmenter(tmp_path, capsys):
    from segmentation.upright import main
    from structedit.cli_util import run_cli

    weights = tmp_path / "seg.pt"
    weights.write_bytes(b"not touched")
    (tmp_path / "data").mkdir()
    assert run_cli("segmentation.upright", main, ["--data", str(tmp_path / "data"), "--segmenter", str(weights),
                                                  "--out", str(weights)]) == 2
    assert "is the segmenter's checkpoint" in capsys.readouterr().err and weights.read_bytes() == b"not touched"
