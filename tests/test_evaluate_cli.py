"""`structedit evaluate`: the JSON schema, the paper-style tables and the Identity baseline's numbers."""
import json
import sys
import types

import numpy as np
import pytest
import torch

from structedit.cli_util import run_cli
from structedit.datasets import SynthDataset
from structedit.distances import geo_distance, struct_distance
from structedit.evaluate import Methods, EvalSet, evaluate_generate, main, neighborhood_radius, summarize
from structedit.model_structedit import StructEdit, StructEditConfig
from structedit.model_structurenet import StructureNet, StructureNetConfig
from train_fixtures import synth_dir  # noqa: F401

SMALL = ["--limit", "2", "--radius-sources", "2", "--neighbors", "3", "--quiet", "--threads", "1"]


@pytest.fixture
def tiny_models(tmp_path):
    torch.manual_seed(0)
    se, sn = tmp_path / "se.pt", tmp_path / "sn.pt"
    StructEdit(StructEditConfig(feature_size=16, hidden_size=16)).save_pretrained(se)
    StructureNet(StructureNetConfig(feature_size=16, hidden_size=16, variational=False)).save_pretrained(sn)
    return [str(se), str(sn)]


def evaluate(task, data, out, models, *extra):
    assert main(["--task", task, "--data", str(data), "--json", str(out), "--model", *models, *SMALL, *extra]) == 0
    return json.loads(out.read_text())


def assert_schema(results, methods, columns):
    assert list(results) == methods
    for cols in results.values():
        assert list(cols) == columns
        for cell in cols.values():
            assert set(cell) == {"geo", "st", "geo_ci", "st_ci", "n"} and cell["n"] >= 1
            for key in ("geo", "st"):
                lo, hi = cell[f"{key}_ci"]
                assert np.isfinite(cell[key]) and lo <= cell[key] + 1e-12 and cell[key] <= hi + 1e-12


def test_recon_table_and_identity_is_one_by_construction(synth_dir, tiny_models, tmp_path, capsys):
    results = evaluate("recon", synth_dir, tmp_path / "r.json", tiny_models, "--kinds", "chair")
    assert_schema(results, ["Identity", "StructureNet", "StructEdit"], ["chair", "avg"])
    assert results["Identity"]["chair"]["geo"] == pytest.approx(1.0, abs=1e-9)
    assert results["Identity"]["chair"]["st"] == pytest.approx(1.0, abs=1e-9)
    out = capsys.readouterr().out
    assert "| E_r^geo | Identity |" in out and "| E_r^st |" in out and "r_N: geo" in out


def test_transfer_columns_and_identity_equal_a_direct_computation(synth_dir, tiny_models, tmp_path):
    results = evaluate("transfer", synth_dir, tmp_path / "t.json", tiny_models)
    columns = ["chair", "sofa", "stool", "chair->sofa", "chair->stool", "avg"]
    assert_schema(results, ["Identity", "StructureNet", "StructEdit"], columns)
    data = SynthDataset(synth_dir, "test")
    radius = neighborhood_radius(EvalSet.from_data(data, data.kinds, 3, 0), 2, progress=False)
    _, kind = data.column_kinds("chair->stool")
    tuples = data.transfer_tuples("chair->stool")[:2]
    geo = np.mean([geo_distance(data.load(kind, d), data.load(kind, c)) for _, _, c, d in tuples])
    st = np.mean([struct_distance(data.load(kind, d), data.load(kind, c)) for _, _, c, d in tuples])
    assert results["Identity"]["chair->stool"]["geo"] == pytest.approx(geo / radius.geo)
    assert results["Identity"]["chair->stool"]["st"] == pytest.approx(st / radius.st)
    avg = np.mean([results["StructEdit"][c]["geo"] for c in columns[:-1]])
    assert results["StructEdit"]["avg"]["geo"] == pytest.approx(avg)


@pytest.mark.slow
def test_distance_workers_give_the_same_numbers(synth_dir, tiny_models, tmp_path):
    one = evaluate("transfer", synth_dir, tmp_path / "1.json", tiny_models, "--kinds", "chair", "sofa")
    two = evaluate("transfer", synth_dir, tmp_path / "2.json", tiny_models, "--kinds", "chair", "sofa",
                   "--workers", "2")
    assert one == two


def test_generate_identity_covers_with_the_radius(synth_dir):
    data = SynthDataset(synth_dir, "test", kinds=["sofa"])
    test = EvalSet.from_data(data, data.kinds, 3, 0)
    radius = neighborhood_radius(test, 2, progress=False)
    units, detail_units = evaluate_generate(test, Methods({}, {}), radius, 2, 5, [0.5], 8, 0, progress=False)
    results, details = summarize(units, 100, 0), summarize(detail_units, 100, 0)
    identity = details["Identity"]["sofa"]
    assert identity["geo_c"] == pytest.approx(1.0) and identity["st_c"] == pytest.approx(1.0)
    assert identity["geo_q"] <= identity["geo_c"] + 1e-9  # one sample: its nearest neighbour vs the mean
    assert results["Identity"]["sofa"]["geo"] == pytest.approx(identity["geo_q"] + identity["geo_c"])


def test_generate_schema_with_three_structurenet_sigmas(synth_dir, tiny_models, tmp_path, capsys):
    results = evaluate("generate", synth_dir, tmp_path / "g.json", tiny_models, "--kinds", "stool",
                       "--samples", "3", "--limit", "1")
    assert_schema(results, ["Identity", "StructureNet_0.2", "StructureNet_0.5", "StructureNet_1", "StructEdit"],
                  ["stool", "avg"])
    assert "E_q / E_c / E_qc" in capsys.readouterr().out


def test_first_sources_visit_every_block_and_intervals_are_paired(synth_dir):
    data = SynthDataset(synth_dir, "test", kinds=["chair"])
    test = EvalSet.from_data(data, data.kinds, 3, 0)
    blocks = len(test.blocks["chair"])
    first = test.sources["chair"][:blocks]
    assert len({data.source(i) for i in first}) == blocks  # --limit B: every test source once
    assert sorted(test.sources["chair"]) == sorted(sum(test.blocks["chair"].values(), []))
    values = np.arange(20.0)
    units = {"a": {"chair": {"geo": values}}, "b": {"chair": {"geo": values + 1}}}
    out = summarize(units, 200, 0)
    lo, hi = out["a"]["chair"]["geo_ci"]
    assert lo < values.mean() < hi and hi - lo < 6  # sd of the mean ~1.3: interval ~5 wide
    assert out["b"]["chair"]["geo_ci"] == pytest.approx([lo + 1, hi + 1])  # the same resamples
    assert out["a"]["avg"]["geo"] == pytest.approx(values.mean()) and out["a"]["avg"]["n"] == 20


def test_segment_and_image_tasks_pass_their_arguments_on(monkeypatch):
    seen = {}
    for name in ("segmentation.evaluate", "imaging.evaluate"):
        module = types.ModuleType(name)
        module.main = lambda argv, name=name: seen.setdefault(name, list(argv)) and 0
        monkeypatch.setitem(sys.modules, name, module)
    assert main(["--task", "segment", "--data", "x", "--json", "o.json"]) == 0
    assert main(["--json", "o.json", "--task=image", "--limit", "3"]) == 0
    assert seen == {"segmentation.evaluate": ["--data", "x", "--json", "o.json"],
                    "imaging.evaluate": ["--json", "o.json", "--limit", "3"]}


def test_bad_input_is_a_one_line_error(tmp_path, capsys):
    argv = ["--task", "recon", "--data", str(tmp_path / "missing"), "--json", str(tmp_path / "o.json")]
    assert run_cli("structedit evaluate", main, argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("structedit evaluate: error:") and len(err.splitlines()) == 1
    assert run_cli("structedit evaluate", main, argv[:4] + ["--json", "o.json", "--limit", "0"]) == 2


def test_a_folder_without_transfer_tuples_fails_before_any_work(synth_dir, tiny_models, tmp_path, capsys,
                                                                 monkeypatch):
    import shutil

    import structedit.evaluate

    data = tmp_path / "no_tuples"
    shutil.copytree(synth_dir, data)
    index = json.loads((data / "index.json").read_text())
    index["transfer"] = {}
    (data / "index.json").write_text(json.dumps(index))
    monkeypatch.setattr(structedit.evaluate, "neighborhood_radius", lambda *a, **k: pytest.fail("did work"))
    argv = ["--task", "transfer", "--data", str(data), "--json", str(tmp_path / "t.json"), "--model", *tiny_models]
    assert run_cli("structedit evaluate", main, argv) == 2
    err = capsys.readouterr().err
    assert "no edit-transfer tuples" in err and err.count("\n") == 1
    assert not (tmp_path / "t.json").exists()
