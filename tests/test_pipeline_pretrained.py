"""The bundled models end to end on the example files (slow; a missing or broken bundled file fails)."""
import json
from pathlib import Path

import numpy as np
import pytest

from pipeline import EditPipeline, read_cloud
from pipeline.cli import analogy_main, edit_main
from pipeline.edit_pipeline import SEGMENT_PASSES
from structedit.cli_util import run_cli

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
pytestmark = pytest.mark.slow


@pytest.fixture(autouse=True)
def _restore_threads():
    import torch

    threads = torch.get_num_threads()
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def pipe():
    pipe = EditPipeline.from_pretrained()
    pipe.load("segmenter", "editor")
    return pipe


def check_result(result, n_in):
    for cloud, s in zip(result.clouds, result.summaries):
        assert len(cloud) == s.points_out == s.points_kept + s.points_added
        assert s.points_in == n_in and s.points_kept + s.points_deleted == n_in
        assert np.isfinite(cloud.points).all()
        assert set(np.unique(cloud.properties["is_new"])) <= {0, 1}


def test_generate_on_the_example_chair(pipe):
    cloud = read_cloud(EXAMPLES / "chair.ply")
    result = pipe.generate(cloud, n=3, seed=0)
    assert len(result.clouds) == 3
    check_result(result, len(cloud))
    assert len(result.source_shape.leaves()) >= 3  # the segmenter found several parts
    assert pipe.component("segmenter").passes == SEGMENT_PASSES  # the bundled segmenter's default is 4
    lo, hi = cloud.points.min(0), cloud.points.max(0)
    kept = result.clouds[0].points[result.clouds[0].properties["is_new"] == 0]
    assert ((kept > lo - 0.5 * (hi - lo)) & (kept < hi + 0.5 * (hi - lo))).all()  # still in the input's frame


def test_transfer_between_example_clouds(pipe):
    result = pipe.transfer(EXAMPLES / "like_a.ply", EXAMPLES / "like_b.ply", EXAMPLES / "chair.ply")
    check_result(result, 4000)


def test_cli_on_the_example(tmp_path):
    out = tmp_path / "edits"
    assert run_cli("edit_pointcloud", edit_main, [str(EXAMPLES / "chair.ply"), "-n", "2", "--out", str(out)]) == 0
    summary = json.loads((out / "chair_summary.json").read_text())
    assert len(summary["edits"]) == 2 and (out / "chair_preview.png").stat().st_size > 1000


def test_image_analogy_on_the_example_images(pipe, tmp_path):
    pipe.load("image_encoder")
    out = tmp_path / "a"
    assert run_cli("pointcloud_analogy", analogy_main, [str(EXAMPLES / "edit_a.png"), str(EXAMPLES / "edit_b.png"),
                                                       str(EXAMPLES / "chair.ply"), "--out", str(out)]) == 0
    assert len(json.loads((out / "chair_summary.json").read_text())["edits"]) == 1
