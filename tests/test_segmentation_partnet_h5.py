"""PartNet's ins_seg_h5 release as segmenter training and test data (fixtures written here in its format)."""
import json

import numpy as np
import pytest

from structedit.box import sample_box_surfaces

from test_segmentation_label_space import partnet_chair

h5py = pytest.importorskip("h5py")


def write_ins_seg(folder, split: str, shapes, points_per_shape: int = 1200):
    """``<split>-00.h5`` (pts, label: PartNet leaf ids) and ``<split>-00.json`` (one entry per node) in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    pts, labels, meta = [], [], []
    for k, shape in enumerate(shapes):
        leaves = [p for p in shape.parts() if p.is_leaf]
        points, which = sample_box_surfaces(np.stack([p.box for p in leaves]), points_per_shape, k)
        leaf_id = {id(p): 10 + i for i, p in enumerate(leaves)}  # PartNet's ids are arbitrary integers
        nodes = []
        for path, part in shape.walk():
            ids = [leaf_id[id(q)] for _, q in part.walk() if q.is_leaf]
            nodes.append({"part_name": path, "leaf_id_list": ids})
        pts.append(points)
        labels.append(np.array([10 + i for i in which]))
        meta.append({"model_id": f"m{k}", "anno_id": str(100 + k), "ins_seg": nodes})
    with h5py.File(folder / f"{split}-00.h5", "w") as f:
        f["pts"], f["label"] = np.stack(pts).astype(np.float32), np.stack(labels).astype(np.int32)
    (folder / f"{split}-00.json").write_text(json.dumps(meta))


def test_the_points_keep_their_leaf_instances_and_the_rules_come_from_the_nesting(tmp_path):
    from segmentation.label_space import load_split

    write_ins_seg(tmp_path / "Chair", "train", [partnet_chair(2), partnet_chair(0)])
    data = load_split(tmp_path, "train")
    assert data.kinds == ("Chair",) and data.ids("Chair") == ["100", "101"]
    space = data.label_space()
    assert space.categories == ("chair",) and space.repeated == {"chair/chair_arm"}
    shape = data.load("Chair", "100")
    points, leaf = data.labelled_points("Chair", "100")
    labels = [p.label for p in shape.leaves()]
    assert sorted(labels) == sorted(p.label for p in partnet_chair(2).leaves())
    assert [p.label for p in shape.root.children].count("chair_arm") == 2  # one per side, from the points
    for k, part in enumerate(shape.leaves()):  # every point sits on its leaf's box
        assert np.all(np.abs(points[leaf == k] - part.box[:3]) <= part.box[3:6] / 2 + 1e-4)


def test_training_and_evaluation_read_ins_seg_h5(tmp_path):
    from segmentation.evaluate import main as evaluate
    from segmentation.train import main as train

    for split, arms in (("train", (2, 0, 2)), ("test", (0,))):
        write_ins_seg(tmp_path / "data" / "Chair", split, [partnet_chair(a) for a in arms])
    run = tmp_path / "run"
    assert train(["--data", str(tmp_path / "data" / "Chair"), "--out", str(run), "--steps", "1", "--batch", "2",
                  "--points", "256", "--tiny"]) == 0
    out = tmp_path / "eval.json"
    assert evaluate(["--data", str(tmp_path / "data"), "--json", str(out), "--segmenter", str(run / "segmenter.pt"),
                     "--points", "256", "--limit", "1"]) == 0
    assert json.loads(out.read_text())["n"] == 1
    assert evaluate(["--data", str(tmp_path / "data"), "--json", str(out), "--points", "256", "--limit", "1"]) == 0
    assert json.loads(out.read_text())["model"] == "furniture_segmenter"  # auto: the one that knows PartNet's labels


def test_a_label_outside_the_taxonomy_is_one_clear_error(tmp_path):
    from segmentation.label_space import load_split
    from structedit.errors import InputError

    write_ins_seg(tmp_path / "Chair", "train", [partnet_chair(0)])
    meta = json.loads((tmp_path / "Chair" / "train-00.json").read_text())
    meta[0]["ins_seg"][1]["part_name"] = "chair/wing"
    (tmp_path / "Chair" / "train-00.json").write_text(json.dumps(meta))
    with pytest.raises(InputError, match="chair/wing"):
        load_split(tmp_path / "Chair", "train")


def test_a_file_without_its_points_names_the_missing_key(tmp_path):
    from segmentation.label_space import load_split
    from structedit.errors import InputError

    write_ins_seg(tmp_path / "Chair", "train", [partnet_chair(0)])
    with h5py.File(tmp_path / "Chair" / "train-00.h5", "a") as f:
        del f["pts"]
    with pytest.raises(InputError, match=r"train-00.h5: not a PartNet ins_seg_h5 file \(no pts dataset\)"):
        load_split(tmp_path / "Chair", "train")


def test_a_shape_with_nan_points_or_no_labelled_point_names_its_file_and_anno_id(tmp_path):
    """Both were tracebacks from deep inside the hierarchy builder, naming no file."""
    from segmentation.label_space import load_split
    from structedit.errors import InputError

    write_ins_seg(tmp_path / "Chair", "train", [partnet_chair(0), partnet_chair(1)])
    with h5py.File(tmp_path / "Chair" / "train-00.h5", "a") as f:
        pts = f["pts"][...]
        pts[1, 7] = np.nan
        f["pts"][...] = pts
    with pytest.raises(InputError, match=r"train-00.h5: shape 101: its points hold NaN or infinite numbers"):
        load_split(tmp_path / "Chair", "train")
    write_ins_seg(tmp_path / "Chair", "train", [partnet_chair(0), partnet_chair(1)])
    meta = json.loads((tmp_path / "Chair" / "train-00.json").read_text())
    for node in meta[0]["ins_seg"]:
        node["leaf_id_list"] = [999]
    (tmp_path / "Chair" / "train-00.json").write_text(json.dumps(meta))
    with pytest.raises(InputError, match=r"train-00.h5: shape 100: no point has a label of its ins_seg leaves"):
        load_split(tmp_path / "Chair", "train")
