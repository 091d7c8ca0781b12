"""PartSegmenter end to end (tiny random network; the bundled weights in the slow test), the CLIs."""
import json
import math

import numpy as np
import pytest

from segmentation.clouds import CloudConfig, make_cloud, transform_shape
from segmentation.point_io import PointCloudError, read_cloud
from segmentation.segmenter import PartSegmenter, resolve_weights
from structedit import load_shape, struct_distance
from structedit.quaternion import quat_to_matrix
from segmentation_fixtures import chair, one_thread, tiny_model, write_tiny_synth  # noqa: F401

pytestmark = pytest.mark.usefixtures("one_thread")


@pytest.fixture(scope="module")
def tiny_segmenter():
    return PartSegmenter(tiny_model())


def check_result(result, points):
    shape = result.shape
    shape.validate()
    parts = shape.parts()
    n = len(points)
    assert result.point_part.shape == result.semantic.shape == result.instance.shape == (n,)
    assert ((result.point_part >= 0) & (result.point_part < len(parts))).all()
    assert all(parts[k].is_leaf for k in np.unique(result.point_part))
    leaf_ids = {shape.taxonomy.id(p) for p in shape.taxonomy.paths if shape.taxonomy.is_leaf(p)}
    assert set(np.unique(result.semantic)) <= leaf_ids
    assert len(result.confidence) == len(shape.leaves())
    leaves = shape.leaves()
    for i in np.flatnonzero(result.instance >= 0)[::13]:  # each point lies in its leaf's box (input frame)
        box = leaves[result.instance[i]].box
        local = (points[i] - box[:3]) @ quat_to_matrix(box[6:10])
        assert (np.abs(local) <= box[3:6] / 2 + 1e-6 * (1 + np.abs(points).max())).all()


def test_segment_any_count_and_scale(tiny_segmenter):
    cloud = make_cloud(chair(), np.random.default_rng(0), CloudConfig(n_points=700))
    for scale, shift in ((1.0, 0.0), (250.0, 1000.0)):
        points = cloud.points.astype(np.float64) * scale + shift
        result = tiny_segmenter.segment(points, seed=1)
        check_result(result, points)
        assert np.all(np.abs(result.shape.root.center - (points.min(0) + points.max(0)) / 2) < 0.6 * scale)
    small = cloud.points[:40]  # fewer points than the network's input: sampled with repeats
    check_result(tiny_segmenter.segment(small), small)
    again = tiny_segmenter.segment(cloud.points, seed=1, yaw=0.0)
    assert np.array_equal(again.point_part, tiny_segmenter.segment(cloud.points, seed=1, yaw=0.0).point_part)
    np.testing.assert_array_equal(tiny_segmenter.semantic_probabilities(cloud.points, seed=1), again.semantic_prob)
    assert not np.array_equal(tiny_segmenter.semantic_probabilities(cloud.points, seed=2), again.semantic_prob)


def test_a_turned_cloud_is_segmented_as_the_original_and_mapped_back(tiny_segmenter):
    """The network sees ``points @ yaw_matrix(yaw).T``: a copy turned by ``a`` segmented with
    ``yaw + a`` gets the same labels, with boxes turned by ``a`` (the shape is in the input's frame)."""
    from segmentation.orientation import yaw_matrix

    cloud = make_cloud(chair(), np.random.default_rng(3), CloudConfig(n_points=700))
    points = cloud.points.astype(np.float64)
    turned = points @ yaw_matrix(-1.0).T
    a = tiny_segmenter.segment(points, seed=2, yaw=0.3)
    b = tiny_segmenter.segment(turned, seed=2, yaw=1.3)
    assert b.yaw == pytest.approx(1.3) and a.yaw == pytest.approx(0.3)
    np.testing.assert_array_equal(a.semantic, b.semantic)
    assert (a.point_part == b.point_part).mean() > 0.99
    check_result(b, turned)  # every point inside its leaf's (turned back) box
    centres = np.stack([p.box[:3] for p in a.shape.leaves()]) @ yaw_matrix(-1.0).T
    np.testing.assert_allclose(np.stack([p.box[:3] for p in b.shape.leaves()]), centres, atol=1e-4)
    searched = tiny_segmenter.segment(turned, seed=2)
    assert len(searched.yaw_scores) == 4 and searched.features.ndim == 1
    check_result(searched, turned)


def test_a_small_cloud_is_fed_whole_and_repeated_only_up_to_the_first_centres(tiny_segmenter):
    rng = np.random.default_rng(0)
    n, centres = tiny_segmenter.config.n_points, tiny_segmenter.config.centres[0]
    assert sorted(tiny_segmenter._subsample(n + 10, rng)) != list(range(n + 10))
    assert len(set(tiny_segmenter._subsample(n + 10, rng))) == n
    middle = (n + centres) // 2  # between the centre count and the input size: all points, once
    assert sorted(tiny_segmenter._subsample(middle, rng)) == list(range(middle))
    few = tiny_segmenter._subsample(centres // 2, rng)
    assert len(few) == centres and set(few) == set(range(centres // 2))


def test_segment_rejects_bad_points(tiny_segmenter):
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        tiny_segmenter.segment(np.zeros((0, 3)))
    with pytest.raises(ValueError, match="NaN"):
        tiny_segmenter.segment(np.array([[0.0, np.nan, 0.0]] * 5))


def test_save_load_round_trip_and_cli(tmp_path, tiny_segmenter):
    from segmentation.cli import main

    weights = tmp_path / "seg.pt"
    tiny_segmenter.save_pretrained(weights)
    loaded = PartSegmenter.from_pretrained(weights)
    cloud = make_cloud(chair(), np.random.default_rng(2), CloudConfig(n_points=500))
    a, b = tiny_segmenter.segment(cloud.points), loaded.segment(cloud.points)
    assert a.shape.num_nodes() == b.shape.num_nodes()
    np.save(tmp_path / "cloud.npy", cloud.points)
    assert main([str(tmp_path / "cloud.npy"), "--out", str(tmp_path / "parts.json"),
                 "--labels", str(tmp_path / "labelled.ply"), "--model", str(weights), "--force"]) == 0  # untrained
    shape = load_shape(tmp_path / "parts.json")
    labelled = read_cloud(tmp_path / "labelled.ply")
    props = labelled.properties
    assert len(props["part"]) == 500 and props["part"].max() < shape.num_nodes()
    np.testing.assert_allclose(labelled.points, cloud.points, atol=1e-6)  # the input's points, in its order
    assert set(props) == {"semantic", "instance", "part"}
    with pytest.raises(FileNotFoundError):
        resolve_weights(tmp_path / "nothing.pt")


def test_segment_cli_segments_a_large_cloud_from_a_subset_and_labels_every_point(tmp_path, tiny_segmenter, capsys,
                                                                                 monkeypatch):
    import segmentation.subset
    from segmentation.cli import main

    monkeypatch.setattr(segmentation.subset, "MAX_SEGMENT_POINTS", 300)
    weights = tmp_path / "seg.pt"
    tiny_segmenter.save_pretrained(weights)
    points = make_cloud(chair(), np.random.default_rng(2), CloudConfig(n_points=900)).points.astype(np.float64)
    np.save(tmp_path / "big.npy", points)
    assert main([str(tmp_path / "big.npy"), "--out", str(tmp_path / "parts.json"), "--labels",
                 str(tmp_path / "big.ply"), "--segmenter", str(weights), "--force"]) == 0
    assert "900 points: segmenting a random subset of 300" in capsys.readouterr().err
    part = read_cloud(tmp_path / "big.ply").properties["part"]
    seen = segmentation.subset.seeded_subset(900, 300, 0)
    rest = np.setdiff1d(np.arange(900), seen)
    nearest = seen[np.linalg.norm(points[rest, None] - points[None, seen], axis=2).argmin(axis=1)]
    assert len(part) == 900 and (part[rest] == part[nearest]).all()  # each takes its nearest segmented point's


def test_segment_cli_leaves_points_without_coordinates_out_and_labels_them_minus_one(tmp_path, tiny_segmenter, capsys):
    """As edit_pointcloud: NaN rows are left out with a warning; --labels still has every input row."""
    from segmentation.cli import main

    weights = tmp_path / "seg.pt"
    tiny_segmenter.save_pretrained(weights)
    points = make_cloud(chair(), np.random.default_rng(2), CloudConfig(n_points=400)).points.astype(np.float64)
    points[[5, 77]] = np.nan
    np.save(tmp_path / "holes.npy", points)
    assert main([str(tmp_path / "holes.npy"), "--out", str(tmp_path / "p.json"), "--labels", str(tmp_path / "l.npy"),
                 "--segmenter", str(weights), "--force"]) == 0
    assert "left out 2 points with NaN or infinite coordinates" in capsys.readouterr().err
    labels = np.load(tmp_path / "l.npy")
    assert labels.shape == (400, 6) and (labels[[5, 77], 3:] == -1).all() and (np.delete(labels, [5, 77], 0)[:, 5] >= 0).all()
    np.save(tmp_path / "few.npy", points[:200])  # too few to segment: said so, not "not furniture"
    with pytest.raises(PointCloudError, match="only 198 points, at least 256 are needed"):  # 2 of the 200 are NaN
        main([str(tmp_path / "few.npy"), "--out", str(tmp_path / "f.json"), "--segmenter", str(weights)])


def test_a_cloud_written_twice_segments_as_the_cloud(tmp_path, tiny_segmenter):
    """Twin points at distance 0 would leave the segmenter's neighbourhoods no shape (the seat and
    legs came out as zero-size boxes): the distinct points are segmented, the twins take their labels."""
    from segmentation.cli import main

    weights = tmp_path / "seg.pt"
    tiny_segmenter.save_pretrained(weights)
    points = make_cloud(chair(), np.random.default_rng(4), CloudConfig(n_points=400)).points.astype(np.float64)
    np.save(tmp_path / "once.npy", points)
    np.save(tmp_path / "twice.npy", np.concatenate([points, points])[np.random.default_rng(0).permutation(800)])
    for name in ("once", "twice"):
        assert main([str(tmp_path / f"{name}.npy"), "--out", str(tmp_path / f"{name}.json"), "--labels",
                     str(tmp_path / f"{name}_labels.npy"), "--segmenter", str(weights), "--force"]) == 0
    assert (tmp_path / "once.json").read_bytes() == (tmp_path / "twice.json").read_bytes()
    once, twice = (np.load(tmp_path / f"{n}_labels.npy") for n in ("once", "twice"))
    by_point = {tuple(row[:3]): tuple(row[3:]) for row in once}
    assert all(by_point[tuple(row[:3])] == tuple(row[3:]) for row in twice)


def test_segment_cli_reads_other_up_axes_and_refuses_degenerate_clouds(tmp_path, tiny_segmenter, capsys):
    from segmentation.cli import main
    from segmentation.orientation import up_matrix
    from structedit.cli import main as structedit

    weights = tmp_path / "seg.pt"
    tiny_segmenter.save_pretrained(weights)
    points = make_cloud(chair(), np.random.default_rng(2), CloudConfig(n_points=500)).points.astype(np.float64)
    np.save(tmp_path / "y.npy", points)
    np.save(tmp_path / "z.npy", points @ up_matrix("z"))  # the same cloud with z up
    for name, up in (("y", "y"), ("z", "z")):
        assert main([str(tmp_path / f"{name}.npy"), "--up", up, "--out", str(tmp_path / f"{name}.json"),
                     "--labels", str(tmp_path / f"{name}.ply"), "--segmenter", str(weights), "--force"]) == 0
    y, z = read_cloud(tmp_path / "y.ply"), read_cloud(tmp_path / "z.ply")
    assert (y.properties["part"] == z.properties["part"]).all()
    np.testing.assert_allclose(z.points, points @ up_matrix("z"), atol=1e-5)  # written in the input's frame
    centres = lambda f: np.stack([p.box[:3] for p in load_shape(tmp_path / f).leaves()])
    np.testing.assert_allclose(centres("z.json"), centres("y.json") @ up_matrix("z"), atol=1e-4)
    capsys.readouterr()
    np.savetxt(tmp_path / "same.xyz", np.ones((400, 3)))
    assert structedit(["segment", str(tmp_path / "same.xyz"), "--out", str(tmp_path / "o.json")]) == 2
    err = capsys.readouterr().err
    assert "one spot" in err and "--force" in err and err.count("\n") == 1


def test_segment_cli_writes_labels_as_columns_never_over_its_input_and_both_files_or_neither(tmp_path, tiny_segmenter,
                                                                                             capsys):
    from structedit.cli import main

    weights = tmp_path / "seg.pt"
    tiny_segmenter.save_pretrained(weights)
    points = make_cloud(chair(), np.random.default_rng(2), CloudConfig(n_points=500)).points.astype(np.float64)
    np.save(tmp_path / "c.npy", points)
    np.savetxt(tmp_path / "c.xyz", points)
    run = lambda *argv: main(["segment", *map(str, argv), "--segmenter", str(weights), "--force"])
    for name in ("c.npy", "c.xyz"):  # formats without names: the labels are the last three columns
        assert run(tmp_path / name, "--out", tmp_path / "p.json", "--labels", tmp_path / f"l_{name}") == 0
        table = np.load(tmp_path / f"l_{name}") if name.endswith(".npy") else np.loadtxt(tmp_path / f"l_{name}")
        assert table.shape == (500, 6)
        np.testing.assert_allclose(table[:, :3], points, atol=1e-6)
        assert 0 <= table[:, 5].min() and table[:, 5].max() < load_shape(tmp_path / "p.json").num_nodes()
    capsys.readouterr()
    before = (tmp_path / "c.xyz").read_bytes()
    assert run(tmp_path / "c.xyz", "--out", tmp_path / "q.json", "--labels", tmp_path / "c.xyz") == 2
    assert "would overwrite the input" in capsys.readouterr().err
    assert run(tmp_path / "c.xyz", "--out", tmp_path / "c.xyz") == 2
    assert (tmp_path / "c.xyz").read_bytes() == before
    for bad in ("l.pcd", "l.obj", "l.csv", "c.xyz/l.ply"):  # refused (a file where a folder must go): nothing left
        assert run(tmp_path / "c.xyz", "--out", tmp_path / "r.json", "--labels", tmp_path / bad) == 2
        assert not (tmp_path / "r.json").exists()
        if bad == "l.csv":  # the formats that can hold labels, not every format a cloud is read from
            assert ".ply, .npz, .xyz" in capsys.readouterr().err
    assert not [f for f in tmp_path.iterdir() if ".tmp" in f.name]


def test_structedit_segment_errors_are_one_line(tmp_path, capsys):
    from structedit.cli import main

    (tmp_path / "bad.xyz").write_text("1 2\n")
    assert main(["segment", str(tmp_path / "bad.xyz"), "--out", str(tmp_path / "o.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("structedit segment: error:") and "\n" not in err


@pytest.mark.slow
def test_train_and_evaluate_commands(tmp_path):
    from segmentation.evaluate import main as evaluate
    from segmentation.train import main as train

    data = write_tiny_synth(tmp_path / "synth")
    run = tmp_path / "run"
    common = ["--data", str(data), "--out", str(run), "--batch-size", "2", "--points", "128", "--tiny"]
    assert train(common + ["--steps", "2", "--checkpoint-every", "1", "--lr", "1e-3", "--part-balance", "0.5"]) == 0
    from structedit.cli_util import run_cli

    for changed in (["--lr", "0.05"], ["--seed", "9"], ["--part-bal", "0.9"]):  # a resumed run keeps its settings
        assert run_cli("segmentation.train", train, common + ["--steps", "3", "--resume", *changed]) == 2
    assert train(["--data", str(data), "--out", str(run), "--steps", "3", "--resume"]) == 0  # the rest from the run
    import torch

    resumed = torch.load(run / "last.pt", weights_only=True)
    assert resumed["step"] == 3 and resumed["args"]["lr"] == 1e-3 and resumed["args"]["part_balance"] == 0.5
    assert resumed["args"]["tiny"] and resumed["args"]["points"] == 128
    assert train(["--data", str(data), "--out", str(run), "--resume"]) == 0  # keeps --steps 3: nothing more to do
    assert torch.load(run / "last.pt", weights_only=True)["step"] == 3
    import shutil

    other = tmp_path / "other"
    shutil.copytree(data, other)
    (other / "extra.txt").write_text("another file\n")  # other data: another fingerprint
    assert run_cli("segmentation.train", train, ["--data", str(other), "--out", str(run), "--steps", "4", "--resume"]) == 2
    assert torch.load(run / "last.pt", weights_only=True)["step"] == 3
    # fine-tuning from those weights at another resolution; at lr 0 the weights (not the batch-norm
    # statistics) stay the same
    tuned = tmp_path / "tuned"
    assert train(["--data", str(data), "--out", str(tuned), "--batch", "2", "--points", "160", "--tiny", "--steps", "1",
                  "--init", str(run / "segmenter.pt"), "--centres", "40", "10", "--k", "6", "4", "--lr", "0",
                  "--part-balance", "0.5"]) == 0
    start, tuned_state = (torch.load(p / "segmenter.pt", weights_only=True) for p in (run, tuned))
    weights = [k for k in start["model"] if "running" not in k and "num_batches" not in k]
    assert len(weights) > 10 and all(torch.equal(start["model"][k], tuned_state["model"][k]) for k in weights)
    config = tuned_state["config"]
    assert (config["n_points"], config["centres"], config["k"]) == (160, (40, 10), (6, 4))
    # ... and to a network with the local geometry: the shared weights carry over, FP1's new inputs start at 0
    local = tmp_path / "local"
    assert train(["--data", str(data), "--out", str(local), "--batch", "2", "--points", "128", "--tiny", "--steps", "1",
                  "--init", str(run / "segmenter.pt"), "--local-k", "5", "--lr", "0"]) == 0
    local_state = torch.load(local / "segmenter.pt", weights_only=True)
    first = "fp1.mlp.layers.0.weight"
    assert local_state["config"]["local_k"] == 5 and any(k.startswith("local.") for k in local_state["model"])
    assert all(torch.equal(start["model"][k], local_state["model"][k]) for k in weights if k != first)
    old_columns = start["model"][first].shape[1]
    assert torch.equal(local_state["model"][first][:, :old_columns], start["model"][first])
    assert not local_state["model"][first][:, old_columns:].any()
    with pytest.raises(ValueError, match="part-balance"):
        train(["--data", str(data), "--out", str(tmp_path / "pb"), "--part-balance", "40"])
    with pytest.raises(ValueError, match="other widths"):
        train(["--data", str(data), "--out", str(tmp_path / "wide"), "--steps", "1", "--init", str(run / "segmenter.pt")])
    out = tmp_path / "eval.json"
    assert evaluate(["--task", "segment", "--data", str(data), "--json", str(out), "--limit", "2",
                     "--points", "256", "--model", str(run / "segmenter.pt"), "--bootstrap", "50", "--quiet"]) == 0
    result = json.loads(out.read_text())
    assert {"miou", "map", "geo", "st"} <= set(result) and result["n"] == 2
    assert 0 <= result["miou"] <= 1 and result["st"] >= 0
    for key in ("miou", "part_miou", "map"):  # bootstrap intervals over the two clouds
        assert 0 <= result[f"{key}_ci"][0] <= result[f"{key}_ci"][1] <= 1
    assert result["st_ci"][0] <= result["st"] <= result["st_ci"][1]
    from segmentation.calibrate import main as calibrate

    calibrated = tmp_path / "calibrated.pt"
    before = (run / "segmenter.pt").read_bytes()
    assert calibrate(["--data", str(data), "--model", str(run / "segmenter.pt"), "--out", str(calibrated),
                      "--clouds", "2", "--points", "256", "--net-points", "192", "--centres", "48", "12", "--k", "6", "4"]) == 0
    assert (run / "segmenter.pt").read_bytes() == before
    written = torch.load(calibrated, weights_only=True)
    offsets = written["class_offsets"]
    assert offsets.shape == (10,) and (written["config"]["n_points"], written["config"]["centres"], written["config"]["k"]) == (192, (48, 12), (6, 4))
    assert all(torch.equal(written["model"][k], start["model"][k]) for k in weights)
    np.testing.assert_allclose(PartSegmenter.from_pretrained(calibrated).class_offsets, offsets.numpy())
    with pytest.raises(ValueError, match="input checkpoint"):
        calibrate(["--data", str(data), "--model", str(calibrated), "--out", str(calibrated)])


@pytest.mark.slow
def test_bundled_weights_segment_a_synthetic_chair_sensibly():
    segmenter = PartSegmenter.from_pretrained()
    shape = chair(back=0, stretcher=0, arm=0)
    cloud = make_cloud(shape, np.random.default_rng(0), CloudConfig(n_points=4096, yaw_max=math.radians(20)))
    truth = transform_shape(shape, cloud.transform)
    result = segmenter.segment(cloud.points)
    check_result(result, cloud.points)
    labelled = cloud.semantic > 0
    classes = {truth.taxonomy.id(p): c + 1 for c, p in enumerate(segmenter.classes)}
    pred = np.array([classes[s] for s in result.semantic])
    assert (pred[labelled] == cloud.semantic[labelled]).mean() > 0.9
    assert struct_distance(truth, result.shape) <= 0.25
    assert sorted(p.label for p in result.shape.root.children) == ["chair_back", "chair_base", "chair_seat"]


def test_split_parallel_bars_and_drop_stray_points():
    from segmentation.segmenter import drop_stray_points, split_parallel

    rng = np.random.default_rng(0)
    bar = lambda y: np.stack([rng.uniform(-0.3, 0.3, 60), y + rng.uniform(-0.008, 0.008, 60),  # noqa: E731
                              rng.uniform(-0.008, 0.008, 60)], 1)
    two = np.concatenate([bar(0.0), bar(0.05)])
    instance = np.zeros(120, dtype=np.int64)
    out, source = split_parallel(two, instance, [2], {2: 0.015}, 5)
    assert source.tolist() == [0, 0] and len(np.unique(out[:60])) == 1 and out[0] != out[60]
    one = bar(0.0)
    out, source = split_parallel(one, np.zeros(60, dtype=np.int64), [2], {2: 0.015}, 5)
    assert source.tolist() == [0] and (out == 0).all()
    out, _ = split_parallel(two, instance, [3], {2: 0.015}, 5)  # a label without a gap: kept whole
    assert (out == 0).all()
    stray = np.concatenate([one, [[2.0, 2.0, 2.0]]])
    kept = drop_stray_points(stray, np.zeros(61, dtype=np.int64), 0.1, 5)
    assert kept[-1] == -1 and (kept[:-1] == 0).all()


def test_a_far_piece_under_a_share_of_its_instance_is_dropped_a_large_one_kept():
    """A seat's mask that also took a piece of a stretcher far below: the piece (10 of 70 points)
    goes, whatever its size in points; a second leg of a mask over two legs (half of it) stays."""
    from segmentation.segmenter import drop_stray_points

    rng = np.random.default_rng(1)
    seat = np.c_[rng.uniform(-0.3, 0.3, 60), rng.uniform(-0.01, 0.01, 60), rng.uniform(-0.3, 0.3, 60)]
    piece = np.c_[rng.uniform(-0.05, 0.05, 10), rng.uniform(-0.41, -0.39, 10), rng.uniform(0.28, 0.3, 10)]
    points, instance = np.concatenate([seat, piece]), np.zeros(70, dtype=np.int64)
    assert (drop_stray_points(points, instance, 0.2, 5) == 0).all()  # 10 points: no stray speck
    kept = drop_stray_points(points, instance, 0.2, 5, share=0.2)
    assert (kept[:60] == 0).all() and (kept[60:] == -1).all()
    legs = np.concatenate([seat[:30] * [0.1, 1, 0.1], seat[30:] * [0.1, 1, 0.1] + [0.6, 0, 0]])
    assert (drop_stray_points(legs, np.zeros(60, dtype=np.int64), 0.2, 5, share=0.2) == 0).all()


def test_a_splinter_rejoins_the_touching_part_of_its_label_a_small_part_of_another_label_stays():
    """A side panel (label 1, 200 points) with a 4-point splinter of its label at its edge and a
    second, 6-point splinter of it across the cabinet; a handle (label 2, 5 points) on the panel."""
    from segmentation.segmenter import merge_fragments

    rng = np.random.default_rng(0)
    panel = np.c_[np.zeros(200), rng.uniform(0, 1, 200), rng.uniform(0, 0.5, 200)]
    splinter = np.c_[np.zeros(4), rng.uniform(1.0, 1.02, 4), rng.uniform(0, 0.05, 4)]
    far = np.c_[np.ones(6), rng.uniform(0, 0.05, 6), rng.uniform(0, 0.05, 6)]
    handle = np.c_[np.full(5, 0.02), rng.uniform(0.5, 0.52, 5), rng.uniform(0.2, 0.22, 5)]
    points = np.concatenate([panel, splinter, far, handle])
    instance = np.repeat([0, 1, 2, 3], [200, 4, 6, 5])
    merged = merge_fragments(points, instance, [1, 1, 1, 2], radius=0.1, max_size=16)
    assert (merged[:204] == 0).all()  # the splinter at the panel's edge joins it
    assert (merged[204:210] == 2).all() and (merged[210:] == 3).all()  # far away / another label: kept
    assert (merge_fragments(points, instance, [1, 1, 1, 2], radius=0.1, max_size=4) == instance).all()


def test_instance_confidence_falls_with_uncertain_masks_and_labels(tiny_segmenter):
    """Two masks with the same network confidence: the one whose points are unsure ranks lower."""
    n, c, k = 40, tiny_segmenter.config.num_classes, tiny_segmenter.config.num_masks
    sem = np.full((n, c + 1), 0.01)
    mask = np.full((n, k + 1), 0.01)
    sem[:20, 1], mask[:20, 0] = 0.9, 0.9  # sure points of mask 0, class 1
    sem[20:, 2], mask[20:, 1] = 0.5, 0.5  # unsure points of mask 1, class 2
    instance, labels, conf = tiny_segmenter._instances(sem, mask, np.full(k, 0.8))
    assert labels == [1, 2] and (instance[:20] == 0).all() and (instance[20:] == 1).all()
    assert conf[0] == pytest.approx(0.8 * 0.9 * 0.9) and conf[1] == pytest.approx(0.8 * 0.5 * 0.5)


def test_class_offsets_fit_raise_miou_and_steer_the_semantic_output(tmp_path, tiny_segmenter):
    from segmentation.calibrate import fit_class_offsets
    from segmentation.metrics import SemanticIoU

    rng = np.random.default_rng(0)
    gt = rng.integers(0, 4, size=3000)  # classes 1..3, 0 = other
    logits = rng.normal(size=(3000, 3)) + 2.0 * (gt[:, None] == np.arange(1, 4))
    logits[:, 2] -= 2.5  # class 3 is under-predicted
    log_prob = logits - np.log(np.exp(logits).sum(1, keepdims=True))
    reference = SemanticIoU(3)
    reference.update(log_prob.argmax(1) + 1, gt)
    offsets, before, after = fit_class_offsets(log_prob, gt)
    assert before == pytest.approx(reference.miou()) and after > before + 0.05
    assert offsets[2] - offsets[:2].mean() > 1.0
    naive = np.zeros(3)  # the same ascent with a full argmax per trial finds the same offsets
    best = before
    for _ in range(4):
        for c in range(3):
            for step in (-0.6, -0.3, -0.15, 0.15, 0.3, 0.6):
                trial = naive.copy()
                trial[c] += step
                metric = SemanticIoU(3)
                metric.update((log_prob + trial).argmax(1) + 1, gt)
                if metric.miou() > best + 1e-6:
                    best, naive = metric.miou(), trial
    np.testing.assert_allclose(offsets, naive)
    assert after == pytest.approx(best)

    cloud = make_cloud(chair(), np.random.default_rng(3), CloudConfig(n_points=400))
    plain = tiny_segmenter.segment(cloud.points)
    assert plain.semantic_prob.shape == (400, len(tiny_segmenter.classes))
    assert (plain.semantic_prob.sum(1) <= 1 + 1e-5).all()
    steered = PartSegmenter(tiny_segmenter.model, class_offsets=np.eye(len(tiny_segmenter.classes))[4] * 1e3)
    weights = tmp_path / "steered.pt"
    steered.save_pretrained(weights)
    loaded = PartSegmenter.from_pretrained(weights).segment(cloud.points)
    target = tiny_segmenter.label_space.taxonomies[0].id(tiny_segmenter.classes[4])
    assert (loaded.semantic == target).all() and not (plain.semantic == target).all()
    np.testing.assert_array_equal(loaded.instance, plain.instance)  # the instances ignore the offsets
    with pytest.raises(ValueError, match="class_offsets"):
        PartSegmenter(tiny_segmenter.model, class_offsets=np.zeros(3))


def test_yaw_search_scores_only_the_mirror_symmetric_pair(tiny_segmenter):
    """A chair is mirror-symmetric left to right, not front to back: of the footprint's four turns the
    network scores only the two that put its symmetry plane across x (NaN for the others), and the
    winner is the better scored of them; a cloud symmetric both ways gets all four scored."""
    from segmentation.orientation import yaw_matrix

    points = make_cloud(chair(), np.random.default_rng(4), CloudConfig(n_points=700)).points.astype(np.float64)
    turned = points @ yaw_matrix(0.7).T
    yaw, scores = tiny_segmenter.find_yaw(turned, seed=0)
    scored = np.flatnonzero(~np.isnan(scores))
    assert len(scored) == 2 and scored[1] - scored[0] == 2
    assert scores[scored].max() == pytest.approx(np.nanmax(scores))
    facing = turned @ yaw_matrix(yaw).T  # the chair in the network's frame: left and right along x
    from segmentation.segmenter import mirror_error

    assert mirror_error(facing) < mirror_error(facing @ yaw_matrix(np.pi / 2).T)
    rng = np.random.default_rng(5)
    box = rng.uniform(-1, 1, (700, 3)) * [1, 0.5, 1]
    assert not np.isnan(tiny_segmenter.find_yaw(box, seed=0)[1]).any()


def test_the_parts_come_from_the_first_pass_alone(tiny_segmenter):
    """More passes refine the per-point semantic labels only: the parts, their boxes and every
    point's part are those of one pass (why ``EditPipeline`` runs ``SEGMENT_PASSES`` = 1)."""
    points = make_cloud(chair(), np.random.default_rng(6), CloudConfig(n_points=700)).points.astype(np.float64)
    one, three = (PartSegmenter(tiny_segmenter.model, passes=p).segment(points, seed=3) for p in (1, 3))
    np.testing.assert_array_equal(one.point_part, three.point_part)
    np.testing.assert_array_equal(one.instance, three.instance)
    np.testing.assert_allclose(np.stack([p.box for p in one.shape.parts()]),
                               np.stack([p.box for p in three.shape.parts()]))
    assert not np.array_equal(one.semantic_prob, three.semantic_prob)
