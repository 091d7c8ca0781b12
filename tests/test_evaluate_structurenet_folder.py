"""`structedit evaluate` on a StructureNet folder: the PartNet protocol (k-NN neighbourhoods inside
the test split, one column per category) and the taxonomy conversion."""
import json

import numpy as np
import pytest
import torch
from core_fixtures import partnet_chair_dict

from structedit.cli_util import run_cli
from structedit.evaluate import main
from structedit.model_structedit import StructEdit, StructEditConfig
from structedit.model_structurenet import StructureNet, StructureNetConfig

SMALL = ["--neighbors", "3", "--radius-sources", "6", "--quiet", "--threads", "1", "--bootstrap", "50",
         "--neighbor-points", "64"]


@pytest.fixture
def chair_folder(tmp_path):
    """chair_hier with 6 jittered PartNet chairs of 2 to 4 legs, all in test.txt."""
    hier = tmp_path / "real" / "chair_hier"
    hier.mkdir(parents=True)
    rng = np.random.default_rng(0)

    def jitter(node):
        node["box"][:6] = (np.array(node["box"][:6]) * (1 + 0.1 * rng.standard_normal(6))).tolist()
        node["box"][3:6] = np.abs(node["box"][3:6]).tolist()
        for child in node.get("children", []):
            jitter(child)

    for anno_id in range(6):
        shape = partnet_chair_dict()
        legs = shape["children"][2]["children"][0]["children"]
        del legs[: anno_id % 3]
        jitter(shape)
        (hier / f"{anno_id}.json").write_text(json.dumps(shape))
    (hier / "test.txt").write_text("".join(f"{i}\n" for i in range(6)))
    return tmp_path / "real"


def tiny(tmp_path, taxonomy):
    torch.manual_seed(0)
    se, sn = tmp_path / f"se_{taxonomy}.pt", tmp_path / f"sn_{taxonomy}.pt"
    StructEdit(StructEditConfig(feature_size=16, hidden_size=16, taxonomy=taxonomy)).save_pretrained(se)
    StructureNet(StructureNetConfig(feature_size=16, hidden_size=16, variational=False,
                                    taxonomy=taxonomy)).save_pretrained(sn)
    return [str(se), str(sn)]


@pytest.mark.parametrize("taxonomy", ["partnet_chair", "synthetic"])
def test_recon_on_a_structurenet_folder_has_a_column_per_category(chair_folder, tmp_path, taxonomy, capsys):
    out = tmp_path / "r.json"
    assert main(["--task", "recon", "--data", str(chair_folder), "--json", str(out),
                 "--model", *tiny(tmp_path, taxonomy), *SMALL]) == 0
    results = json.loads(out.read_text())
    assert list(results) == ["Identity", "StructureNet", "StructEdit"]
    for cols in results.values():
        assert list(cols) == ["chair", "avg"] and cols["chair"]["n"] == 6
    # r_N is the mean over all 6 sources' neighbourhoods, so Identity is 1 by construction
    assert results["Identity"]["chair"]["geo"] == pytest.approx(1.0, abs=1e-9)
    assert results["Identity"]["chair"]["st"] == pytest.approx(1.0, abs=1e-9)
    assert "chair: r_N: geo" in capsys.readouterr().out


def test_generate_on_a_structurenet_folder(chair_folder, tmp_path):
    out = tmp_path / "g.json"
    assert main(["--task", "generate", "--data", str(chair_folder / "chair_hier"), "--json", str(out),
                 "--model", *tiny(tmp_path, "partnet_chair"), "--samples", "2", "--sigmas", "0.5",
                 "--limit", "2", *SMALL]) == 0
    results = json.loads(out.read_text())
    assert set(results) == {"Identity", "StructureNet_0.5", "StructEdit"}
    assert all(cols["chair"]["n"] == 2 and cols["chair"]["geo"] > 0 for cols in results.values())


def test_transfer_and_unconvertible_taxonomies_are_refused(chair_folder, tmp_path, capsys):
    args = ["--data", str(chair_folder), "--json", str(tmp_path / "x.json"), *SMALL]
    code = run_cli("structedit evaluate", main, ["--task", "transfer", "--model", *tiny(tmp_path, "partnet_chair"), *args])
    assert code == 2 and "needs a `structedit synth` folder" in capsys.readouterr().err
    code = run_cli("structedit evaluate", main, ["--task", "recon", "--model", *tiny(tmp_path, "partnet_table"), *args])
    assert code == 2 and "no conversion" in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()


def test_struct_neighbourhoods_rank_by_structure(chair_folder):
    from structedit.datasets import StructureNetDataset
    from structedit.evaluate import EvalSet

    data = StructureNetDataset(chair_folder, "test", categories=["chair"])
    test = EvalSet.from_knn(data, "chair", 1, 0, 64, False, metric="struct")
    # chairs i and i + 3 have the same number of legs: the structurally nearest (distance 0)
    assert {i: test.neighbors("chair", i)[0] for i in data.ids("chair")} == {str(i): str((i + 3) % 6) for i in range(6)}


def test_struct_neighbourhoods_are_refused_for_a_synth_folder(tmp_path, capsys):
    folder = tmp_path / "synth"
    folder.mkdir()
    (folder / "index.json").write_text("{}")  # refused before the folder is read
    code = run_cli("structedit evaluate", main, ["--task", "recon", "--data", str(folder), "--json",
                                                 str(tmp_path / "x.json"), "--neighborhood", "struct", *SMALL])
    assert code == 2 and "--neighborhood is for StructureNet folders" in capsys.readouterr().err


def test_each_category_folder_finds_its_bundled_real_models():
    from structedit.evaluate import real_models

    assert real_models("recon", "storagefurniture") == ["real_storage_structedit_vae", "real_storage_structurenet_ae"]
    assert real_models("generate", "table") == ["real_table_structedit_vae", "real_table_structurenet_vae"]
    assert real_models("recon", "bed") is None


def test_kinds_take_a_categorys_root_label_for_its_folder(tmp_path, capsys):
    """Storage furniture's folder is storagefurniture_hier, its root label storage_furniture: both name it."""
    from shapeassembly_fixtures import cabinet_text, write_program

    from structedit.cli import main as structedit_main

    programs = tmp_path / "programs"
    for k in range(6):
        write_program(programs, f"{k}", cabinet_text(width=0.8 + 0.1 * k, shelves=1 + k % 3))
    assert structedit_main(["import-shapeassembly", str(programs), "--category", "storage", "--out",
                            str(tmp_path / "real"), "--test-fraction", "0.9", "--quiet"]) == 0
    for kinds in ("storage_furniture", "storagefurniture"):
        out = tmp_path / f"{kinds}.json"
        assert main(["--task", "recon", "--data", str(tmp_path / "real"), "--json", str(out), "--kinds", kinds,
                     *SMALL]) == 0
        assert list(json.loads(out.read_text())["Identity"]) == ["storagefurniture", "avg"]
