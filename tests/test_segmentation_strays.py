"""Stray points (a scan's outliers) are found and left out before the cloud is normalised and
segmented; the points of a surface never are."""
import numpy as np
import pytest

from segmentation.strays import stray_mask
from structedit.box import sample_box_surfaces


def test_isolated_points_are_strays_and_surface_samples_and_repeats_are_not():
    boxes = np.array([[0, 0, 0, 1.0, 0.05, 0.6, 1, 0, 0, 0], [0.4, -0.5, 0.25, 0.04, 1.0, 0.04, 1, 0, 0, 0]])
    surface, _ = sample_box_surfaces(boxes, 6000, 0)
    assert not stray_mask(surface).any()
    assert not stray_mask(np.repeat(surface, 9, axis=0)).any()  # repeated points: the median of positive reaches
    far = np.random.default_rng(1).uniform(-3, 3, size=(12, 3)) + [0, 0, 5]
    mask = stray_mask(np.concatenate([surface, far]))
    assert mask[len(surface):].all() and not mask[:len(surface)].any()
    assert not stray_mask(surface[:4]).any()  # too few points to judge


@pytest.mark.slow
def test_ten_strays_around_the_example_chair_change_nothing_the_pipeline_finds(tmp_path):
    """10 strays (0.25% of its points) out to three times its size made it a refused "table"."""
    from pathlib import Path

    from pipeline import EditPipeline, read_cloud

    cloud = read_cloud(Path(__file__).resolve().parents[1] / "examples" / "chair.ply")
    lo, hi = cloud.points.min(axis=0), cloud.points.max(axis=0)
    far = (lo + hi) / 2 + (np.random.default_rng(0).random((10, 3)) - 0.5) * 3 * (hi - lo)
    noisy = cloud.subset(np.r_[np.arange(len(cloud)), np.zeros(10, dtype=int)])
    noisy = noisy.with_points(np.concatenate([cloud.points, far]), noisy.normals)
    pipe = EditPipeline.from_pretrained()
    clean, scanned = pipe.segment(cloud), pipe.segment(noisy)
    assert scanned.stray_points == 10 and clean.stray_points == 0
    np.testing.assert_array_equal(scanned.kept, np.arange(len(cloud)))  # the input's points stayed, the strays did not
    assert scanned.shape.root.label == clean.shape.root.label == "chair"
    assert sorted(p.label for p in scanned.shape.leaves()) == sorted(p.label for p in clean.shape.leaves())
