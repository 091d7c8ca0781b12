"""`structedit train` reads a StructureNet/PartNet folder (`<cat>_hier/*.json` + split lists) too."""
import json

import numpy as np
import pytest
from core_fixtures import partnet_chair_dict
from train_fixtures import TINY

from structedit.train import main


@pytest.fixture
def partnet_folder(tmp_path):
    """A chair_hier folder of 4 jittered copies of a PartNet-format chair."""
    example = partnet_chair_dict()
    hier = tmp_path / "partnet" / "chair_hier"
    hier.mkdir(parents=True)
    rng = np.random.default_rng(0)
    for anno_id in range(4):
        def jitter(node):
            node["box"][:6] = (np.array(node["box"][:6]) * (1 + 0.05 * rng.standard_normal(6))).tolist()
            node["box"][3:6] = np.abs(node["box"][3:6]).tolist()
            for child in node.get("children", []):
                jitter(child)
        shape = json.loads(json.dumps(example))
        jitter(shape)
        (hier / f"{anno_id}.json").write_text(json.dumps(shape))
    (hier / "train.txt").write_text("0\n1\n2\n3\n")
    return tmp_path / "partnet"


def test_structurenet_and_structedit_train_on_a_structurenet_folder(partnet_folder, tmp_path, capfd):
    run = tmp_path / "snet"
    assert main(["--data", str(partnet_folder), "--model", "structurenet", "--variant", "ae", "--out", str(run),
                 "--steps", "2", "--batch-size", "2", "--threads", "1", "--workers", "0", *TINY]) == 0
    from structedit import StructureNet

    model = StructureNet.from_pretrained(str(run / "checkpoint.pt"))
    assert model.taxonomy.name == "partnet_chair"
    run = tmp_path / "se"
    assert main(["--data", str(partnet_folder), "--model", "structedit", "--neighborhood", "geo", "--k", "2",
                 "--out", str(run), "--steps", "2", "--batch-size", "2", "--threads", "1", "--workers", "0",
                 "--quiet", *TINY]) == 0
    assert "neighbourhoods" not in capfd.readouterr().err  # --quiet: the neighbourhoods' bar too


def test_kinds_the_folder_does_not_hold_and_resume_with_overwrite_are_refused(partnet_folder, tmp_path, capsys):
    from structedit.cli_util import run_cli

    base = ["--data", str(partnet_folder), "--model", "structurenet", "--steps", "1", "--workers", "0", *TINY]
    assert run_cli("structedit train", main, [*base, "--out", str(tmp_path / "r"), "--kinds", "sofa"]) == 2
    assert "holds no sofa (its kinds: chair)" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()  # no empty run folder left by a run that could not start
    assert run_cli("structedit train", main, [*base, "--out", str(tmp_path / "r"), "--resume", "--overwrite"]) == 2
    assert "choose one" in capsys.readouterr().err


def test_synthetic_pairs_need_a_synth_folder(partnet_folder, tmp_path, capsys):
    from structedit.cli_util import run_cli

    code = run_cli("structedit train", main, ["--data", str(partnet_folder), "--out", str(tmp_path / "r"),
                                              "--steps", "1", *TINY])
    assert code == 2
    assert "--neighborhood synthetic needs" in capsys.readouterr().err


def test_pair_options_are_refused_for_a_structurenet(partnet_folder, tmp_path, capsys):
    from structedit.cli_util import run_cli

    assert run_cli("structedit train", main, ["--data", str(partnet_folder), "--model", "structurenet", "--out",
                                              str(tmp_path / "r"), "--neighborhood", "geo", *TINY]) == 2
    assert "--neighborhood chooses StructEdit's training pairs" in capsys.readouterr().err


def test_a_damaged_shape_stops_the_run_before_its_first_step(partnet_folder, tmp_path, capsys):
    """One of four files with a label the taxonomy lacks: a 1-step run would never draw it; every
    file is read before step 0, so no run starts on a folder that fails later."""
    from structedit.cli_util import run_cli

    bad = partnet_folder / "chair_hier" / "3.json"
    shape = json.loads(bad.read_text())
    shape["children"][0]["label"] = "chair_wings"
    bad.write_text(json.dumps(shape))
    run = tmp_path / "r"
    assert run_cli("structedit train", main, ["--data", str(partnet_folder), "--model", "structurenet", "--out",
                                              str(run), "--steps", "1", "--workers", "0", *TINY]) == 2
    err = capsys.readouterr().err
    assert "3.json" in err and "chair_wings" in err and err.count("\n") == 1
    assert not (run / "checkpoint.pt").exists()


def test_a_shape_with_more_than_ten_children_under_a_node_is_left_out_with_a_note(partnet_folder, tmp_path, capsys):
    """Real PartNet folders hold such shapes (StructureNet's release lists the rest separately): no
    model can hold one, so it is left out of the run, and the rest trains; the segmenter's reader too."""
    from segmentation.label_space import CategoryDatasets

    crowded = partnet_folder / "chair_hier" / "2.json"
    shape = json.loads(crowded.read_text())
    legs = shape["children"][2]["children"][0]["children"]
    legs.extend(json.loads(json.dumps(legs[:4])) + json.loads(json.dumps(legs[:3])))  # 11 legs
    crowded.write_text(json.dumps(shape))
    run = tmp_path / "r"
    assert main(["--data", str(partnet_folder), "--model", "structurenet", "--out", str(run), "--steps", "1",
                 "--batch-size", "2", "--threads", "1", "--workers", "0", *TINY]) == 0
    err = capsys.readouterr().err
    assert "note: 1 of 4 chair shapes left out: a node with more than 10 children, e.g. 2 (node " in err
    assert (run / "checkpoint.pt").exists()
    assert CategoryDatasets(partnet_folder, "train").ids("chair") == ["0", "1", "3"]
