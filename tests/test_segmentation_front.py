"""The front model: depth features of a cloud, a fit that tells a cabinet's front from its back, the
segmenter's yaw search asking it, and its round trip through a checkpoint and the fitting command."""
import numpy as np
import pytest

from segmentation.front import FrontModel, depth_features, fit_front, front_pair
from segmentation.orientation import yaw_matrix
from structedit.box import sample_box_surfaces


def cabinet_cloud(rng: np.random.Generator, n: int = 3000) -> np.ndarray:
    """A cabinet facing +z, upright, as points (n, 3) in its own frame: a back sheet, two sides, a
    top and a bottom; two doors with a gap between them and a handle standing out of each."""
    w, h, d = rng.uniform(0.8, 1.2), rng.uniform(0.6, 1.4), rng.uniform(0.35, 0.5)
    t = 0.02
    boxes = [(0, 0, -d / 2, w, h, t), (-w / 2, 0, 0, t, h, d), (w / 2, 0, 0, t, h, d),
             (0, h / 2, 0, w, t, d), (0, -h / 2, 0, w, t, d)]
    gap = rng.uniform(0.02, 0.05)
    for side in (-1, 1):
        boxes.append((side * (w / 4 + gap / 4), 0, d / 2, w / 2 - gap / 2, h, t))  # a door
        boxes.append((side * gap * 2, 0, d / 2 + 0.03, 0.02, h / 4, 0.04))      # its handle
    boxes = np.array([[*b, 1, 0, 0, 0] for b in boxes], dtype=np.float64)
    return sample_box_surfaces(boxes, n, int(rng.integers(1 << 30)))[0]


def turned_clouds(count: int, seed: int) -> list[tuple[np.ndarray, float]]:
    """``count`` cabinet clouds turned by a random yaw within +-45 degrees: (points, yaw)."""
    rng = np.random.default_rng(seed)
    clouds = []
    for _ in range(count):
        yaw = rng.uniform(-np.pi / 4, np.pi / 4)
        clouds.append((cabinet_cloud(rng) @ yaw_matrix(yaw).T, yaw))
    return clouds


def test_depth_features_do_not_depend_on_scale_or_position_and_see_a_fixed_count():
    from segmentation.front import FRONT_POINTS, subsample

    points = cabinet_cloud(np.random.default_rng(0), 10000)
    seen = subsample(points, seed=4)
    assert len(seen) == FRONT_POINTS and np.array_equal(seen, subsample(points, seed=4))
    f = depth_features(seen)
    assert f.ndim == 1 and np.isfinite(f).all()
    assert np.allclose(depth_features(seen * 3.0 + 5.0), f)
    half_turned = seen * np.array([-1, 1, -1])
    assert not np.allclose(depth_features(half_turned), f)  # the front and the back differ


def test_a_fitted_front_model_tells_a_cabinets_front_from_its_back():
    train = [front_pair(p, yaw) for p, yaw in turned_clouds(40, 1)]
    weights, C, accuracy = fit_front(train, seed=0)
    assert accuracy >= 0.9 and C > 0
    model = FrontModel({"storage_furniture": weights})
    held_out = [front_pair(p, yaw) for p, yaw in turned_clouds(20, 2)]
    found = [model.weights["storage_furniture"] @ (f - b) > 0 for f, b in held_out]
    assert np.mean(found) >= 0.9
    wrong = FrontModel({"storage_furniture": -weights})  # a model that learnt the opposite
    assert np.mean([wrong.weights["storage_furniture"] @ (f - b) > 0 for f, b in held_out]) <= 0.1


def test_the_yaw_search_turns_to_the_side_the_front_model_calls_the_front(tmp_path):
    from dataclasses import replace

    from segmentation import PartSegmenter
    from segmentation.network import PartSegNet
    from segmentation.train import tiny_config
    from test_segmentation_label_space import two_categories

    space = replace(two_categories(), wide=frozenset({"table"}))
    segmenter = PartSegmenter(PartSegNet(tiny_config(num_classes=len(space.classes), n_points=256)), space)
    points = cabinet_cloud(np.random.default_rng(3)) @ yaw_matrix(0.3).T
    train = [front_pair(p, yaw) for p, yaw in turned_clouds(40, 1)]
    weights = fit_front(train)[0]
    yaws = {}
    for sign in (1, -1):
        segmenter.front = FrontModel({"table": sign * weights})
        yaws[sign], _ = segmenter.find_yaw(points, category="table")
    assert abs(np.angle(np.exp(1j * (yaws[1] + 0.3)))) < np.pi / 4  # the true front: the turn undone
    assert abs(np.angle(np.exp(1j * (yaws[-1] - yaws[1] - np.pi)))) < 1e-6  # the other model: half a turn on
    segmenter.front = FrontModel({"table": weights})
    segmenter.save_pretrained(tmp_path / "seg.pt")
    loaded = PartSegmenter.from_pretrained(tmp_path / "seg.pt")
    assert np.allclose(loaded.front.weights["table"], weights, atol=1e-6)
    assert np.isclose(loaded.find_yaw(points, category="table")[0], yaws[1])
    assert loaded.resized(128).front is loaded.front


def test_the_fitting_command_writes_a_copy_with_the_front_model(tmp_path):
    from segmentation import PartSegmenter
    from segmentation.front import main as fit
    from segmentation.train import main as train
    from test_segmentation_label_space import write_folder

    data = write_folder(tmp_path / "data")
    run = tmp_path / "run"
    assert train(["--data", str(data), "--out", str(run), "--steps", "1", "--batch", "2", "--points", "256",
                  "--tiny"]) == 0
    out = tmp_path / "front.pt"
    assert fit(["--data", str(data), "--segmenter", str(run / "segmenter.pt"), "--out", str(out),
                "--categories", "table", "--clouds", "6"]) == 0
    segmenter = PartSegmenter.from_pretrained(out)
    assert "table" in segmenter.front and "chair" not in segmenter.front
    assert PartSegmenter.from_pretrained(run / "segmenter.pt").front is None  # the input is left as it was
    from structedit.errors import InputError

    with pytest.raises(InputError, match="no train shapes of sofa"):
        fit(["--data", str(data), "--segmenter", str(run / "segmenter.pt"), "--out", str(out),
             "--categories", "sofa"])
