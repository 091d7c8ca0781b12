"""Clouds from StructureNet's per-part point sets (``<cat>_geo/<id>.npz``)."""
import numpy as np
import pytest

from segmentation.clouds import CloudConfig
from segmentation.geo_clouds import geo_cloud, geo_path, read_part_points
from structedit.box import sample_box_surfaces
from structedit.errors import InputError

from pipeline_fixtures import table
from test_segmentation_label_space import write_folder
from train_fixtures import synth_dir  # noqa: F401


def part_points(shape, per_part: int = 1000) -> np.ndarray:
    """(P, per_part, 3): points on each node's box, indexed by node id (pre-order ids)."""
    parts = shape.parts()
    for k, p in enumerate(parts):
        p.id = k
    return np.stack([sample_box_surfaces(p.box[None], per_part, k)[0] for k, p in enumerate(parts)])


def test_a_geo_cloud_takes_each_leafs_points_and_labels_them():
    shape = table()
    sets = part_points(shape)
    cfg = CloudConfig(n_points=3000, outlier_max_fraction=0.0, noise_max=0.0, yaw_max=0.0, scale_range=(1, 1),
                      shift_max=0.0)
    cloud = geo_cloud(shape, sets, np.random.default_rng(0), cfg)
    leaves = shape.leaves()
    assert len(cloud.points) == 3000 and set(np.unique(cloud.leaf)) == set(range(len(leaves)))
    for k, leaf in enumerate(leaves):
        mine = cloud.points[cloud.leaf == k]
        assert np.abs(mine - leaf.box[:3]).max(axis=0) == pytest.approx(leaf.box[3:6] / 2, abs=1e-5)
    top = int(np.flatnonzero([p.label == "board" for p in leaves])[0])
    assert (cloud.leaf == top).mean() > 0.5  # area-weighted: the top has most of the surface


def test_training_and_evaluation_read_the_geo_files(tmp_path):
    import json

    from segmentation.evaluate import main as evaluate
    from segmentation.label_space import load_split
    from segmentation.train import main as train
    from structedit.partnet_io import load_shape

    data = write_folder(tmp_path / "data")
    for hier in sorted(data.glob("*_hier/*.json")):
        shape = load_shape(hier)
        path = geo_path(hier)
        path.parent.mkdir(exist_ok=True)
        np.savez(path, parts=part_points(shape).astype(np.float32))
    dataset = load_split(data, "train")
    assert read_part_points(geo_path(dataset.path("table", "0")), dataset.load("table", "0")).shape[1:] == (1000, 3)
    run = tmp_path / "run"
    assert train(["--data", str(data), "--out", str(run), "--steps", "1", "--batch", "2", "--points", "256",
                  "--tiny", "--points-from", "geo"]) == 0
    out = tmp_path / "eval.json"
    assert evaluate(["--data", str(data), "--json", str(out), "--segmenter", str(run / "segmenter.pt"),
                     "--points", "256", "--limit", "2", "--points-from", "geo"]) == 0
    assert json.loads(out.read_text())["points_from"] == "geo"
    (data / "table_geo" / "3.npz").write_bytes(b"not a zip")
    with pytest.raises(InputError, match="not a StructureNet point file"):
        evaluate(["--data", str(data), "--json", str(out), "--segmenter", str(run / "segmenter.pt"),
                  "--points", "256", "--limit", "2", "--points-from", "geo"])


def test_auto_takes_the_geo_points_where_a_shape_has_them_and_its_boxes_elsewhere(tmp_path):
    from segmentation.geo_clouds import dataset_cloud
    from segmentation.label_space import load_split
    from structedit.partnet_io import load_shape

    data = write_folder(tmp_path / "data")
    hier = sorted(data.glob("table_hier/*.json"))[0]
    shape = load_shape(hier)
    sets = part_points(shape)
    sets[:, :, 1] += 5.0  # far from the boxes: a cloud of these points is told from a box-sampled one
    geo_path(hier).parent.mkdir(exist_ok=True)
    np.savez(geo_path(hier), parts=sets.astype(np.float32))
    dataset = load_split(data, "train")
    cfg = CloudConfig(n_points=500, outlier_max_fraction=0.0, noise_max=0.0, yaw_max=0.0, scale_range=(1, 1),
                      shift_max=0.0)
    with_file, without = hier.stem, next(i for i in dataset.ids("table") if i != hier.stem)
    _, cloud = dataset_cloud(dataset, "table", with_file, np.random.default_rng(0), cfg, "auto")
    assert cloud.points[:, 1].min() > 4.0
    _, cloud = dataset_cloud(dataset, "table", without, np.random.default_rng(0), cfg, "auto")
    assert cloud.points[:, 1].max() < 4.0
    with pytest.raises(InputError, match="no point file"):
        dataset_cloud(dataset, "table", without, np.random.default_rng(0), cfg, "geo")


def test_auto_samples_the_boxes_of_a_synth_folder_which_has_no_point_sets(synth_dir):
    from segmentation.geo_clouds import dataset_cloud
    from segmentation.label_space import load_split

    dataset = load_split(synth_dir, "train")
    kind = dataset.kinds[0]
    shape_id = dataset.ids(kind)[0]
    cfg = CloudConfig(n_points=300)
    _, auto = dataset_cloud(dataset, kind, shape_id, np.random.default_rng(0), cfg, "auto")
    _, boxes = dataset_cloud(dataset, kind, shape_id, np.random.default_rng(0), cfg, "boxes")
    assert np.array_equal(auto.points, boxes.points)
    with pytest.raises(InputError, match="need a StructureNet folder"):
        dataset_cloud(dataset, kind, shape_id, np.random.default_rng(0), cfg, "geo")
