"""``python -m imaging.train`` end to end on a tiny synthetic folder with a tiny StructureNet."""
import numpy as np

from imaging.image_to_structure import ImageToStructure
from imaging.render import render_shape
from imaging.train import main
from imaging_fixtures import tiny_chair, tiny_structurenet
from test_imaging_evaluate import stool_data  # noqa: F401 (fixture)


def test_train_command_renders_trains_resumes_and_exports(stool_data, tmp_path):  # noqa: F811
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
    model.predict(render_shape(tiny_chair(), size=40)).validate()
