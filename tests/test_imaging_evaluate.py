"""``structedit evaluate --task image`` on a tiny synthetic folder with tiny random models."""
import json

import numpy as np
import pytest

from imaging.evaluate import image_descriptor, main, nearest_shapes
from imaging.render import render_shape
from structedit.synthetic.writer import write_dataset
from imaging_fixtures import single_box_shape, tiny_chair
from test_imaging_cli import _weights


def test_nearest_finds_the_same_picture_under_brightness_change():
    shapes = [tiny_chair(0.2, 0.3), tiny_chair(0.9, 0.7), single_box_shape([0, 0, 0], [0.2, 0.9, 0.2])]
    gallery = np.stack([render_shape(s, size=48, colors="shaded") for s in shapes])
    darker = (gallery[1:2].astype(int) * 0.8).astype(np.uint8)
    assert nearest_shapes(image_descriptor(darker), image_descriptor(gallery), np.array([7, 8, 9])).tolist() == [8]


@pytest.fixture(scope="module")
def stool_data(tmp_path_factory):
    root = tmp_path_factory.mktemp("synth")
    write_dataset(root / "d", sources=2, seed=0, kinds=["stool"], workers=1, progress=False)
    return root / "d"


@pytest.mark.parametrize("views,style", [("unseen", "random"), ("training", "clean")])
def test_evaluate_writes_all_methods(stool_data, tmp_path, views, style):
    out = tmp_path / "r.json"
    code = main(["--task", "image", "--data", str(stool_data), "--json", str(out), "--limit", "2",
                 "--gallery", "3", "--gallery-views", "1", "--weights", _weights(tmp_path), "--views", views,
                 "--style", style])
    assert code == 0
    results = json.loads(out.read_text())
    assert set(results) == {"encoder", "nearest", "ceiling"}
    for r in results.values():
        assert set(r) == {"geo", "st", "geo_ci", "st_ci", "n"} and r["n"] == 2
        assert np.isfinite([r["geo"], r["st"]]).all() and r["geo"] >= 0
        for key in ("geo", "st"):  # the bootstrap interval holds the mean
            assert r[f"{key}_ci"][0] <= r[key] + 1e-12 and r[key] <= r[f"{key}_ci"][1] + 1e-12


def test_quiet_and_bootstrap(stool_data, tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["--task", "image", "--data", str(stool_data), "--json", str(out), "--limit", "2", "--gallery", "3",
                 "--gallery-views", "1", "--weights", _weights(tmp_path), "--bootstrap", "1", "--quiet"]) == 0
    assert capsys.readouterr().err == ""  # no progress bars
    for r in json.loads(out.read_text()).values():  # one resample: an interval of one draw's mean
        assert r["geo_ci"][0] == r["geo_ci"][1] and r["st_ci"][0] == r["st_ci"][1]


def test_bad_limit_is_an_error(stool_data, tmp_path):
    with pytest.raises(ValueError, match="--limit"):
        main(["--data", str(stool_data), "--json", str(tmp_path / "r.json"), "--limit", "0"])
