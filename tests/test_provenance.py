"""Checkpoints record their provenance, and ``structedit info`` prints it."""
import json
import shutil

import pytest
import torch
from train_fixtures import synth_dir, train_args  # noqa: F401 (fixture)

from structedit.cli import main as structedit_main
from structedit.provenance import data_fingerprint, git_state
from structedit.train import main as train


def test_fingerprint_follows_the_content_not_the_place_or_the_time(synth_dir, tmp_path):  # noqa: F811
    copy = tmp_path / "copy"
    shutil.copytree(synth_dir, copy)  # new mtimes, new path
    fingerprint, files = data_fingerprint(synth_dir)
    assert fingerprint.startswith("sha256:") and files == 3 * 5 * 12 + 3 * 2 + 5 + 1
    assert data_fingerprint(copy) == (fingerprint, files)
    split = copy / "chair" / "train.txt"
    ids = split.read_text().split()
    split.write_text("\n".join(reversed(ids)) + "\n")  # same size, another list
    assert data_fingerprint(copy)[0] != fingerprint
    split.write_text("\n".join(ids) + "\n")
    assert data_fingerprint(copy)[0] == fingerprint
    (copy / "chair" / "00000.json").write_text("{}")
    assert data_fingerprint(copy)[0] != fingerprint
    with pytest.raises(FileNotFoundError):
        data_fingerprint(tmp_path / "missing")


def test_git_state_outside_a_checkout(tmp_path):
    assert git_state(tmp_path) == (None, None)


def test_train_records_provenance_through_resume_stop_and_export(synth_dir, tmp_path, capsys):  # noqa: F811
    run, bundle = tmp_path / "run", tmp_path / "bundle.pt"
    assert train(train_args(synth_dir, run, "--model", "structurenet", "--steps", "6", "--schedule", "cosine",
                            "--seed", "3", "--stop-after", "2")) == 0
    first = torch.load(run / "checkpoint.pt", weights_only=True)
    record = first["provenance"]
    assert first["step"] == 2 and first["total_steps"] == 6  # stopped; the run is still 6 steps long
    assert record["steps"] == 2 and record["seed"] == 3 and record["split"] == "train"
    assert record["data"] == str(synth_dir) and record["data_fingerprint"] == data_fingerprint(synth_dir)[0]
    assert "cosine" in record["schedule"] and "step 6" in record["schedule"]
    (only,) = record["invocations"]
    assert only["command"].startswith("structedit train --data ") and "--stop-after 2" in only["command"]
    assert (only["start_step"], only["end_step"]) == (0, 2)
    import os

    assert only["cwd"] == os.getcwd()  # where the command's relative paths are read from
    commit, _ = git_state()
    assert only["git_commit"] == commit  # None outside a git checkout
    assert train(["--out", str(run), "--resume", "--threads", "1", "--export", str(bundle)]) == 0
    record = torch.load(bundle, weights_only=True)["provenance"]
    assert record["steps"] == 6
    assert [(i["start_step"], i["end_step"]) for i in record["invocations"]] == [(0, 2), (2, 6)]
    assert record["invocations"][1]["command"].endswith(f"--export {bundle}")

    capsys.readouterr()
    assert structedit_main(["info", str(bundle)]) == 0
    text = capsys.readouterr().out
    assert "StructureNet" in text and "parameters" in text and "hidden_size: 16" in text
    assert "data_fingerprint: sha256:" in text and "seed: 3" in text and "--stop-after 2" in text
    assert "no provenance recorded" not in text
    assert structedit_main(["info", str(bundle), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["provenance"]["steps"] == 6 and info["parameters"] == sum(
        v.numel() for v in torch.load(bundle, weights_only=True)["model"].values())


def test_info_on_a_file_without_provenance_and_bad_input(tmp_path, capsys):
    from structedit import StructureNet
    from structedit.model_structurenet import StructureNetConfig

    old = tmp_path / "old.pt"
    StructureNet(StructureNetConfig(hidden_size=8, feature_size=8)).save_pretrained(old)
    assert structedit_main(["info", str(old)]) == 0
    assert "provenance: no provenance recorded" in capsys.readouterr().out
    (tmp_path / "junk.pt").write_text("not a checkpoint")
    assert structedit_main(["info", str(tmp_path / "junk.pt")]) == 2
    assert structedit_main(["info", str(tmp_path / "missing.pt")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("structedit info: error:") for line in err)
    assert err[0].endswith("junk.pt: not a readable model checkpoint (not a torch save file)")  # it said "(110)"
    assert "furniture_segmenter" in err[1] and "table_image_encoder" in err[1]  # every package's bundled names


def test_info_finds_the_bundled_files_of_every_package(capsys):
    for name, model in (("structedit_vae", "StructEdit"), ("furniture_segmenter", "PartSegNet"),
                        ("table_image_encoder", "ImageEncoder")):
        assert structedit_main(["info", name]) == 0
        assert f"model: {model}" in capsys.readouterr().out


@pytest.mark.slow
def test_segmenter_training_and_calibration_chain_their_provenance(synth_dir, tmp_path):  # noqa: F811
    from segmentation.calibrate import main as calibrate
    from segmentation.train import main as seg_train

    run, tuned, calibrated = tmp_path / "run", tmp_path / "tuned", tmp_path / "cal.pt"
    common = ["--data", str(synth_dir), "--batch", "2", "--points", "128", "--tiny"]
    assert seg_train(common + ["--out", str(run), "--steps", "2", "--seed", "5"]) == 0
    assert seg_train(common + ["--out", str(run), "--steps", "3", "--seed", "5", "--resume"]) == 0
    record = torch.load(run / "segmenter.pt", weights_only=True)["provenance"]
    assert record["steps"] == 3 and record["seed"] == 5 and len(record["invocations"]) == 2
    assert record["parent"] is None and "cosine" in record["schedule"]
    assert seg_train(common + ["--out", str(tuned), "--steps", "1", "--init", str(run / "segmenter.pt")]) == 0
    tuned_record = torch.load(tuned / "last.pt", weights_only=True)["provenance"]
    assert tuned_record["parent"]["provenance"] == record and len(tuned_record["parent"]["sha256"]) == 64
    assert calibrate(["--data", str(synth_dir), "--model", str(tuned / "segmenter.pt"), "--out", str(calibrated),
                      "--clouds", "2", "--points", "256", "--seed", "7"]) == 0
    cal_record = torch.load(calibrated, weights_only=True)["provenance"]
    assert cal_record["seed"] == 7 and cal_record["clouds"] == 2 and cal_record["steps"] == 0
    assert cal_record["parent"]["provenance"]["parent"]["provenance"] == record
    assert cal_record["invocations"][0]["command"].startswith("python -m segmentation.calibrate --data ")


BUNDLED = ("structedit/weights/structedit_vae.pt", "structedit/weights/structedit_ae.pt",
           "structedit/weights/structurenet_ae.pt", "structedit/weights/structurenet_vae.pt",
           "segmentation/weights/segmenter.pt", "segmentation/weights/furniture_segmenter.pt",
           "imaging/weights/image_encoder.pt",
           *(f"structedit/weights/real_{category}_{model}.pt" for category in ("chair", "table", "storage")
             for model in ("structedit_vae", "structurenet_ae", "structurenet_vae")))


@pytest.mark.parametrize("relative", BUNDLED)
def test_info_reads_every_bundled_file(relative, capsys):
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / relative
    assert structedit_main(["info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["parameters"] > 10_000 and info["config"]
    record = info["provenance"]  # files trained before provenance existed have none (never invented)
    assert record is None or (record["data_fingerprint"].startswith("sha256:") and record["invocations"])
