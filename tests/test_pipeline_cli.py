"""edit_pointcloud / pointcloud_analogy with stand-in components: outputs, errors, no partial output."""
import hashlib
import json

import numpy as np
import pytest

from pipeline import EditPipeline, PointCloud, read_cloud, write_cloud
from pipeline.cli import analogy_main, edit_main
from segmentation.point_io import CloudFormat
from structedit.cli_util import run_cli
from structedit.delta import DELETE

from pipeline_fixtures import (DeltaEditor, LookupImageEncoder, OracleSegmenter, chair, identity_delta,
                               labelled_cloud, leaf)


def chair_delta():
    delta = identity_delta(chair())
    delta.box_deltas[3, :3] = [0.05, 0, 0]
    delta.types[7:] = DELETE
    delta.added.append((2, leaf("bar_stretcher", (0, -0.4, 0), (0.5, 0.04, 0.04))))
    return delta


@pytest.fixture
def cloud_file(tmp_path):
    points, _ = labelled_cloud(chair(), 1200)
    colors = np.tile([200, 10, 10], (len(points), 1)).astype(np.uint8)
    path = tmp_path / "chair.ply"
    write_cloud(PointCloud(points, colors=colors, properties={"label": np.arange(len(points), dtype=np.int32)}),
                path, CloudFormat(kind="ply", encoding="ascii"))
    return path


@pytest.fixture(autouse=True)
def _restore_threads():
    """The commands set torch's thread count; give the rest of the session its own back."""
    import torch

    threads = torch.get_num_threads()
    yield
    torch.set_num_threads(threads)


@pytest.fixture
def stand_ins(monkeypatch, cloud_file):
    """from_pretrained -> the oracle segmenter, a fixed-delta editor and a lookup image encoder."""
    points = read_cloud(cloud_file).points
    segmenter = OracleSegmenter((chair(), points))
    encoder = LookupImageEncoder({10: chair(), 20: chair()})
    made = {}

    def fake(cls, **names):
        options = {k: names[k] for k in ("up", "force", "mesh_points", "contact") if k in names}
        made["pipe"] = EditPipeline(segmenter, DeltaEditor(chair_delta()), encoder, **options)
        made["names"] = names
        return made["pipe"]

    monkeypatch.setattr(EditPipeline, "from_pretrained", classmethod(fake))
    return made


def run(main, argv, prog="edit_pointcloud"):
    return run_cli(prog, main, [str(a) for a in argv])


def test_edit_pointcloud_writes_clouds_preview_and_summary(tmp_path, cloud_file, stand_ins, capsys):
    before = hashlib.sha256(cloud_file.read_bytes()).hexdigest()
    out = tmp_path / "edits"
    assert run(edit_main, [cloud_file, "-n", "2", "--out", out]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["chair_edit_00.ply", "chair_edit_00_shape.json", "chair_edit_01.ply", "chair_edit_01_shape.json",
                     "chair_preview.png", "chair_source_shape.json", "chair_summary.json", "chair_viewer.html"]
    edited = read_cloud(out / "chair_edit_00.ply")
    assert edited.format.encoding == "ascii" and edited.colors is not None
    assert {"label", "part", "is_new"} <= set(edited.properties)
    text = (out / "chair_summary.json").read_text()
    summary = json.loads(text)
    assert summary["mode"] == "generate" and len(summary["edits"]) == 2
    assert summary["yaw_scores"] == [0.5, None, 0.25, None] and "NaN" not in text  # strict JSON
    assert summary["edits"][0]["parts_added"] == 1 and summary["edits"][0]["cloud"] == "chair_edit_00.ply"
    assert "chair_edit_00.ply: 1200 ->" in capsys.readouterr().out
    assert hashlib.sha256(cloud_file.read_bytes()).hexdigest() == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_like_transfers_one_edit_and_keeps_the_input_format(tmp_path, stand_ins, capsys):
    points, _ = labelled_cloud(chair(), 1000)
    for name in ("a.xyz", "b.xyz", "c.xyz"):
        np.savetxt(tmp_path / name, points)
    out = tmp_path / "out"
    assert run(edit_main, [tmp_path / "c.xyz", "--like", tmp_path / "a.xyz", tmp_path / "b.xyz", "--out", out,
                           "-n", "3", "--no-preview"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["c_edit_00.xyz", "c_edit_00_shape.json", "c_source_shape.json",
                                                     "c_summary.json", "c_viewer.html"]
    assert np.loadtxt(out / "c_edit_00.xyz").shape[1] == 3
    assert "-n is ignored with --like" in capsys.readouterr().err


def test_pointcloud_analogy(tmp_path, cloud_file, stand_ins):
    import cv2

    for name, value in (("a.png", 10), ("b.png", 20)):
        picture = np.full((16, 16, 3), value, np.uint8)  # the stand-in encoder reads the top-left pixel
        picture[4:12, 6:10] = 255  # not one colour: an image of something
        cv2.imwrite(str(tmp_path / name), picture)
    out = tmp_path / "out"
    assert run(analogy_main, [tmp_path / "a.png", tmp_path / "b.png", cloud_file, "--out", out],
               "pointcloud_analogy") == 0
    summary = json.loads((out / "chair_summary.json").read_text())
    assert summary["mode"] == "analogy" and len(summary["edits"]) == 1
    assert summary["models"] == {"segmenter": "segmenter", "router": "furniture_segmenter",
                                 "editor": "real_chair_structedit_vae"}  # the options given
    assert summary["edits"][0]["set_aside"] is None  # an analogy is not judged


def test_existing_output_folder_needs_overwrite(tmp_path, cloud_file, stand_ins, capsys):
    out = tmp_path / "edits"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert run(edit_main, [cloud_file, "--out", out]) == 2
    err = capsys.readouterr().err
    assert "exists and is not empty" in err and "--overwrite" in err and err.count("\n") == 1
    assert (out / "keep.txt").read_text() == "mine"
    assert run(edit_main, [cloud_file, "--out", out, "--overwrite", "-n", "1", "--no-preview"]) == 0
    assert not (out / "keep.txt").exists() and (out / "chair_edit_00.ply").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_empty_existing_output_folder_is_used(tmp_path, cloud_file, stand_ins):
    out = tmp_path / "edits"
    out.mkdir()
    assert run(edit_main, [cloud_file, "--out", out, "-n", "1", "--no-preview"]) == 0
    assert (out / "chair_edit_00.ply").exists()


def test_the_working_folder_or_a_link_can_be_the_output(tmp_path, cloud_file, stand_ins, monkeypatch):
    """An existing folder stays where it is (a mount point cannot be renamed or removed): the files move in."""
    here, target = tmp_path / "here", tmp_path / "target"
    here.mkdir()
    target.mkdir()
    (tmp_path / "link").symlink_to(target, target_is_directory=True)
    monkeypatch.chdir(here)
    assert run(edit_main, [cloud_file, "--out", ".", "-n", "1", "--no-preview"]) == 0
    assert (here / "chair_edit_00.ply").exists() and not [p for p in here.iterdir() if p.name.startswith(".")]
    (here / "mine.txt").write_text("x")
    assert run(edit_main, [cloud_file, "--out", ".", "-n", "1", "--no-preview", "--overwrite"]) == 0
    assert not (here / "mine.txt").exists() and (here / "chair_summary.json").exists()
    assert not [p for p in here.iterdir() if p.name.startswith(".")] and here.is_dir()
    assert run(edit_main, [cloud_file, "--out", tmp_path / "link", "-n", "1", "--no-preview"]) == 0
    assert (tmp_path / "link").is_symlink() and (target / "chair_edit_00.ply").exists()


def test_a_failed_overwrite_leaves_the_old_files(tmp_path, cloud_file, stand_ins, monkeypatch):
    import pipeline.outputs as outputs

    out = tmp_path / "edits"
    out.mkdir()
    (out / "old.txt").write_text("mine")

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(outputs, "write_result", broken)
    assert run(edit_main, [cloud_file, "--out", out, "-n", "1", "--no-preview", "--overwrite"]) == 2
    assert [p.name for p in out.iterdir()] == ["old.txt"] and (out / "old.txt").read_text() == "mine"


def test_overwrite_never_replaces_the_folder_holding_the_input(tmp_path, cloud_file, stand_ins, capsys):
    assert run(edit_main, [cloud_file, "--out", tmp_path, "--overwrite"]) == 2
    assert "holds the input" in capsys.readouterr().err
    assert cloud_file.exists()


def test_output_that_is_a_file(tmp_path, cloud_file, stand_ins, capsys):
    (tmp_path / "f").write_text("x")
    assert run(edit_main, [cloud_file, "--out", tmp_path / "f"]) == 2
    assert "is not a folder" in capsys.readouterr().err
    assert run(edit_main, [cloud_file, "--out", tmp_path / "f" / "sub"]) == 2
    assert "is not a folder" in capsys.readouterr().err


def test_unwritable_output_parent(tmp_path, cloud_file, stand_ins, capsys):
    """Under /proc not even root can make a folder; elsewhere a read-only parent stands in."""
    from pathlib import Path

    proc = Path("/proc/self")
    locked = proc.parent if proc.is_dir() else tmp_path / "locked"
    if locked != proc.parent:
        locked.mkdir()
        locked.chmod(0o500)
    try:
        assert run(edit_main, [cloud_file, "--out", locked / "structedit_edits"]) == 2
        assert "cannot write" in capsys.readouterr().err
        assert not (locked / "structedit_edits").exists()
    finally:
        if locked != proc.parent:
            locked.chmod(0o700)


def test_failure_midway_leaves_no_output(tmp_path, cloud_file, stand_ins, monkeypatch):
    import pipeline.outputs

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(pipeline.outputs, "save_shape", broken)
    out = tmp_path / "edits"
    assert run(edit_main, [cloud_file, "--out", out]) == 2
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


@pytest.mark.parametrize("name,content,match", [
    ("missing.ply", None, "no such file"),
    ("chair.ply2", "v 0 0 0\n", "unsupported point-cloud format"),
    ("short.ply", "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nend_header\n1\n", "declares 5 vertices"),
    ("nox.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n", "lack x, y or z"),
    ("few.xyz", "\n".join(["0 0 0"] * 50), "only 50 points, at least 256"),
    ("nan.xyz", "\n".join(["nan 0 0"] * 300), "NaN or infinite"),
    ("empty.npy", None, "no points"),
    ("flat.npy", None, "expected an"),
])
def test_bad_inputs_exit_2_with_one_line(tmp_path, stand_ins, capsys, name, content, match):
    path = tmp_path / name
    if name == "empty.npy":
        np.save(path, np.zeros((0, 3)))
    elif name == "flat.npy":
        np.save(path, np.zeros((400, 3, 2)))
    elif content is not None:
        path.write_text(content)
    out = tmp_path / "edits"
    assert run(edit_main, [path, "--out", out]) == 2
    err = capsys.readouterr().err
    assert err.startswith("edit_pointcloud: error: ") and match in err and err.count("\n") == 1
    assert not out.exists()


def test_missing_image(tmp_path, cloud_file, stand_ins, capsys):
    assert run(analogy_main, [tmp_path / "no.png", tmp_path / "no.png", cloud_file], "pointcloud_analogy") == 2
    assert "image not found" in capsys.readouterr().err


def test_large_cloud_warning_is_one_line(tmp_path, stand_ins, capsys, monkeypatch):
    import pipeline.edit_pipeline

    monkeypatch.setattr(pipeline.edit_pipeline, "MAX_SEGMENT_POINTS", 300)
    points, _ = labelled_cloud(chair(), 900)
    np.save(tmp_path / "big.npy", points.astype(np.float32))
    monkeypatch.setattr(EditPipeline, "from_pretrained", classmethod(
        lambda cls, **kw: EditPipeline(OracleSegmenter((chair(), points)), DeltaEditor(chair_delta()),
                                       max_segment_points=300)))
    assert run(edit_main, [tmp_path / "big.npy", "--out", tmp_path / "o", "-n", "1", "--no-preview"]) == 0
    err = capsys.readouterr().err
    assert "edit_pointcloud: warning: 900 distinct points: segmenting a random subset of 300" in err
    out = np.load(tmp_path / "o" / "big_edit_00.npy")
    assert out.dtype == np.float32 and out.shape[1] == 3


def test_bad_n_and_threads(tmp_path, cloud_file, stand_ins, capsys):
    assert run(edit_main, [cloud_file, "-n", "0", "--out", tmp_path / "o"]) == 2
    assert "-n must be from 1 to 256" in capsys.readouterr().err
    for option, value in (("-n", "100000"), ("--pool", "1000000"), ("--pool", "0")):
        assert run(edit_main, [cloud_file, option, value, "--out", tmp_path / "o"]) == 2
        assert f"{option} must be from 1 to" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # refused as it is parsed: no 745 GiB allocation
        edit_main([str(cloud_file), "--points", "99999999999", "--out", str(tmp_path / "o")])
    assert "--points" in capsys.readouterr().err
    assert run(edit_main, [cloud_file, "--threads", "0", "--out", tmp_path / "o"]) == 2
    assert "--threads must be at least 1" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_meshes_are_sampled_and_written_as_ply_clouds(tmp_path, stand_ins):
    import trimesh

    from structedit.quaternion import quat_to_matrix

    boxes = []
    for part in chair().leaves():
        transform = np.eye(4)
        transform[:3, :3], transform[:3, 3] = quat_to_matrix(part.box[6:10]), part.box[:3]
        boxes.append(trimesh.creation.box(extents=part.box[3:6], transform=transform))
    trimesh.util.concatenate(boxes).export(tmp_path / "mesh_chair.obj")
    out = tmp_path / "out"
    assert run(edit_main, [tmp_path / "mesh_chair.obj", "--points", "1500", "-n", "1", "--out", out,
                           "--no-preview", "--up", "y", "--device", "cpu"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["mesh_chair_edit_00.ply", "mesh_chair_edit_00_shape.json",
                                                     "mesh_chair_source_shape.json", "mesh_chair_summary.json",
                                                     "mesh_chair_viewer.html"]
    summary = json.loads((out / "mesh_chair_summary.json").read_text())
    assert summary["mesh_points"] == 1500 and summary["frame"]["up"] == "y" and summary["device"] == "cpu"
    assert stand_ins["names"]["mesh_points"] == 1500


def test_up_axis_reaches_the_pipeline_and_the_summary(tmp_path, cloud_file, stand_ins):
    from segmentation.orientation import up_matrix

    z_up = tmp_path / "z.npy"
    np.save(z_up, read_cloud(cloud_file).points @ up_matrix("z"))
    out = tmp_path / "out"
    assert run(edit_main, [z_up, "--up", "z", "-n", "1", "--out", out, "--no-preview", "--no-contact"]) == 0
    summary = json.loads((out / "z_summary.json").read_text())
    assert summary["frame"]["up"] == "z" and "yaw_degrees" in summary["frame"]
    from scipy.spatial import cKDTree

    given, edited = np.load(z_up), np.load(out / "z_edit_00.npy")
    still = cKDTree(given).query(edited)[0] < 1e-6  # the parts the edit keeps in place (the seat, ...)
    assert 0.3 < still.mean() < 1  # written back in the input's frame


def test_bad_device_and_degenerate_input_are_one_line(tmp_path, cloud_file, stand_ins, capsys):
    assert run(edit_main, [cloud_file, "--device", "warp-drive", "--out", tmp_path / "o"]) == 2
    assert "--device 'warp-drive'" in capsys.readouterr().err
    np.savetxt(tmp_path / "same.xyz", np.ones((400, 3)))
    assert run(edit_main, [tmp_path / "same.xyz", "--out", tmp_path / "o"]) == 2
    err = capsys.readouterr().err
    assert "one spot" in err and "--force" in err and err.count("\n") == 1 and "same.xyz" in err  # names the file
    assert not (tmp_path / "o").exists()
