"""``python -m imaging.train`` end to end on a tiny synthetic folder with a tiny StructureNet."""
import numpy as np
import pytest

from imaging.image_to_structure import ImageToStructure
from imaging.render import render_shape
from imaging.train import main
from structedit.errors import InputError
from imaging_fixtures import tiny_chair, tiny_structurenet
from test_imaging_evaluate import stool_data  # noqa: F401 (fixture)


def test_train_command_renders_trains_resumes_and_exports(stool_data, tmp_path, capsys):  # noqa: F811
    tiny_structurenet(16).save_pretrained(tmp_path / "sn.pt")
    run, export = tmp_path / "run", tmp_path / "enc.pt"
    argv = ["--data", str(stool_data), "--out", str(run), "--structurenet", str(tmp_path / "sn.pt"),
            "--max-shapes", "6", "--views", "2", "--image-size", "32", "--channels", "8,8,16",
            "--batch-size", "4", "--steps", "4", "--eval-every", "2", "--quiet"]
    assert main(argv + ["--export", str(export)]) == 0
    with np.load(run / "renders.npz") as data:
        assert data["images"].shape == (12, 32, 32, 3)
    log = (run / "log.txt").read_text()
    assert '"step": 4' in log and "exported" in log
    assert main([*argv[:-5], "--steps", "6", "--eval-every", "2", "--resume", "--quiet"]) == 0
    assert "resumed from" in (run / "log.txt").read_text()
    import torch

    exported = torch.load(export, weights_only=True)["provenance"]
    assert exported["steps"] == 4 and exported["parent"]["file"] == str(tmp_path / "sn.pt")
    resumed = torch.load(run / "checkpoint.pt", weights_only=True)["provenance"]
    assert resumed["steps"] == 6 and [i["end_step"] for i in resumed["invocations"]] == [4, 6]
    model = ImageToStructure.from_pretrained(export)
    assert model.image_size == 32
    tiny_structurenet(8).save_pretrained(tmp_path / "sn8.pt")
    with pytest.warns(UserWarning, match="other StructureNet weights"), \
            pytest.raises(InputError, match="codes of 16 numbers and the StructureNet .*sn8.pt reads codes of 8"):
        ImageToStructure.from_pretrained(export, tmp_path / "sn8.pt")
    model.predict(render_shape(tiny_chair(), size=40)).validate()
    from structedit.cli_util import run_cli

    for changed in (["--lr", "0.01"], ["--channels", "16,16"], ["--image-size", "64"], ["--seed", "3"]):
        assert run_cli("imaging.train", main, [*argv[:-5], "--steps", "7", "--resume", *changed]) == 2
    bare = ["--data", str(stool_data), "--out", str(run), "--structurenet", str(tmp_path / "sn.pt")]
    assert main([*bare, "--steps", "7", "--eval-every", "2", "--quiet", "--resume"]) == 0  # the rest from the run
    state = torch.load(run / "checkpoint.pt", weights_only=True)
    assert state["step"] == 7 and state["config"]["image_size"] == 32 and state["options"]["batch_size"] == 4
    assert run_cli("imaging.train", main, [*bare[:3], str(tmp_path / "new"), *bare[4:], "--channels", "4,4"]) == 2
    assert not (tmp_path / "new").exists()  # refused before anything is written
    assert main([*bare[:4], "--eval-every", "2", "--quiet", "--resume"]) == 0  # its StructureNet and --steps 7 kept
    assert torch.load(run / "checkpoint.pt", weights_only=True)["step"] == 7
    import shutil

    shutil.copy(tmp_path / "sn.pt", tmp_path / "sn2.pt")
    shutil.copytree(stool_data, tmp_path / "other")
    (tmp_path / "other" / "extra.txt").write_text("another file\n")
    changed_in_place = {**torch.load(tmp_path / "sn.pt", weights_only=True), "note": "changed"}
    assert main([*bare[:4], "--structurenet", str(tmp_path / "sn2.pt"), "--steps", "8", "--eval-every", "2", "--quiet",
                 "--resume"]) == 0  # the same StructureNet by another name (its SHA-256): as the README's commands
    torch.save({**torch.load(tmp_path / "sn.pt", weights_only=True), "note": "another file"}, tmp_path / "sn3.pt")
    for other, words in ((["--data", str(stool_data), "--structurenet", str(tmp_path / "sn3.pt")],
                          "is not the StructureNet the resumed run"),
                         (["--data", str(tmp_path / "other")], "is not the resumed run's data"),
                         (["--data", str(stool_data)], "the resumed run learned the codes of")):
        if words.startswith("the resumed run"):  # the run's own StructureNet (sn2.pt since that resume), changed
            torch.save(changed_in_place, tmp_path / "sn2.pt")
        capsys.readouterr()
        assert run_cli("imaging.train", main, [*bare[2:4], "--steps", "9", "--resume", "--quiet", *other]) == 2
        assert words in capsys.readouterr().err
    assert torch.load(run / "checkpoint.pt", weights_only=True)["step"] == 8


def test_training_and_evaluation_read_a_structurenet_folder(tmp_path):
    """A StructureNet folder of tables (PartNet's vocabulary) with a StructureNet of that vocabulary."""
    import json

    import torch

    from imaging.evaluate import main as evaluate
    from pipeline_fixtures import table
    from structedit.model_structurenet import StructureNet, StructureNetConfig
    from structedit.partnet_io import save_shape

    folder = tmp_path / "data" / "table_hier"
    folder.mkdir(parents=True)
    for i in range(6):
        shape = table()
        for part in shape.parts():
            part.box[[3, 4, 5]] *= 1 + 0.1 * i  # tables of six sizes
        save_shape(shape, folder / f"{i}.json")
    (folder / "train.txt").write_text("0\n1\n2\n3\n")
    (folder / "test.txt").write_text("4\n5\n")
    torch.manual_seed(0)
    StructureNet(StructureNetConfig(feature_size=16, hidden_size=16, variational=False,
                                    taxonomy="partnet_table")).eval().save_pretrained(tmp_path / "sn.pt")
    export = tmp_path / "enc.pt"
    assert main(["--data", str(tmp_path / "data"), "--out", str(tmp_path / "run"), "--structurenet",
                 str(tmp_path / "sn.pt"), "--views", "1", "--image-size", "32", "--channels", "8,8,16",
                 "--batch-size", "2", "--steps", "2", "--eval-every", "2", "--quiet", "--export", str(export)]) == 0
    with np.load(tmp_path / "run" / "renders.npz") as data:
        assert data["images"].shape == (4, 32, 32, 3)  # the four train tables, one view each
    out = tmp_path / "r.json"
    assert evaluate(["--task", "image", "--data", str(tmp_path / "data"), "--json", str(out), "--weights",
                     str(export), "--gallery", "3", "--gallery-views", "1"]) == 0
    results = json.loads(out.read_text())
    assert set(results) == {"encoder", "nearest", "ceiling"} and all(r["geo"] >= 0 for r in results.values())
    assert ImageToStructure.from_pretrained(export).predict(render_shape(table(), size=40)).root.label == "table"
    tiny_structurenet(16).save_pretrained(tmp_path / "synthetic_sn.pt")  # the synthetic vocabulary: refused
    with pytest.raises(InputError, match="partnet_table vocabulary"):
        main(["--data", str(tmp_path / "data"), "--out", str(tmp_path / "run2"), "--structurenet",
              str(tmp_path / "synthetic_sn.pt"), "--steps", "1", "--quiet"])
    assert not (tmp_path / "run2" / "renders.npz").exists()  # refused before rendering
