"""`structedit import-shapeassembly`: a folder of programs -> a StructureNet folder that training reads."""
import json

import numpy as np
import pytest

from structedit.cli import main
from structedit.datasets import StructureNetDataset
from structedit.shapeassembly.importer import held_out_ids
from structedit.synthetic.bounds import box_corners

from shapeassembly_fixtures import CHAIR, STORAGE, write_program

BROKEN = CHAIR.replace("\tattach(seat, Program_1", "\tattach(seat, nowhere", 1)


@pytest.fixture
def chair_programs(tmp_path):
    """Ten chair programs (one broken), each stretched a little differently."""
    src = tmp_path / "programs"
    for k in range(9):
        stretched = CHAIR.replace("Cuboid(1.0, 2.0, 1.0, True)", f"Cuboid(1.0, {2 + k / 10}, 1.0, True)")
        write_program(src, str(100 + k), stretched)
    write_program(src, "200", BROKEN)
    return src


def test_import_writes_a_structurenet_folder_and_lists_failures(chair_programs, tmp_path, capsys):
    out = tmp_path / "sa"
    assert main(["import-shapeassembly", str(chair_programs), "--category", "chair", "--out", str(out),
                 "--test-fraction", "0.3"]) == 0
    hier = out / "chair_hier"
    train = (hier / "train.txt").read_text().split()
    test = (hier / "test.txt").read_text().split()
    assert len(train) + len(test) == 9 and not set(train) & set(test) and len(test) in (2, 3)
    assert sorted(p.stem for p in hier.glob("*.json")) == sorted(train + test)
    failures = (hier / "import_failures.txt").read_text().splitlines()
    assert len(failures) == 1 and failures[0].startswith("200\t") and "200.txt:8:" in failures[0]
    assert "no cuboid nowhere" in failures[0]
    err = capsys.readouterr().err
    assert "skipped 200" in err and "imported 9 chair programs" in err
    data = StructureNetDataset(out, "train")
    assert data.kinds == ("chair",) and data.taxonomy.name == "partnet_chair"
    shape = data.load("chair", train[0])
    assert shape.root.label == "chair" and {c.label for c in shape.root.children} >= {"chair_seat", "chair_base"}
    node = json.loads((hier / f"{train[0]}.json").read_text())
    assert len(node["box"]) == 12  # the file format: centre, size, xdir, ydir
    assert not list(hier.glob(".*"))  # no temporary files left behind


def test_split_is_seeded_and_a_single_split_can_be_imported(chair_programs, tmp_path):
    ids = [str(100 + k) for k in range(9)] + ["200"]
    assert held_out_ids(ids, 0.3, 0) == held_out_ids(list(reversed(ids)), 0.3, 0)
    assert len({frozenset(held_out_ids(ids, 0.3, seed)) for seed in range(5)}) > 1  # the seed matters
    out = tmp_path / "only_test"
    assert main(["import-shapeassembly", str(chair_programs), "--category", "chair", "--out", str(out),
                 "--split", "test", "--test-fraction", "0.3", "--quiet"]) == 0
    hier = out / "chair_hier"
    written = sorted(p.stem for p in hier.glob("*.json"))
    assert written == sorted((hier / "test.txt").read_text().split()) == sorted(held_out_ids(ids, 0.3, 0) - {"200"})
    assert not (hier / "train.txt").exists()


def test_the_other_split_joins_the_first_and_a_stopped_import_changes_nothing(chair_programs, tmp_path, monkeypatch):
    out, args = tmp_path / "sa", ["--category", "chair", "--test-fraction", "0.3", "--quiet"]
    assert main(["import-shapeassembly", str(chair_programs), "--out", str(out), "--split", "test", *args]) == 0
    assert main(["import-shapeassembly", str(chair_programs), "--out", str(out), "--split", "train", *args]) == 0
    hier = out / "chair_hier"
    listed = (hier / "train.txt").read_text().split() + (hier / "test.txt").read_text().split()
    assert sorted(p.stem for p in hier.glob("*.json")) == sorted(listed) and len(listed) == 9
    before = {p.name: p.read_bytes() for p in hier.iterdir()}

    import structedit.shapeassembly.importer as importer
    calls = []

    def stop_at_the_third(*a, **k):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real_label(*a, **k)

    real_label = importer.label_program
    monkeypatch.setattr(importer, "label_program", stop_at_the_third)
    (chair_programs / "100.txt").write_text(CHAIR.replace("Cuboid(1.0, 2.0, 1.0, True)", "Cuboid(1.0, 3.0, 1.0, True)"))
    with pytest.raises(KeyboardInterrupt):
        importer.import_programs(chair_programs, "chair", out, test_fraction=0.3)
    assert {p.name: p.read_bytes() for p in hier.iterdir()} == before  # the folder as it was, nothing staged left
    assert [p.name for p in out.iterdir()] == ["chair_hier"]


def test_hierarchies_of_another_taxonomy_are_not_mixed_in(chair_programs, tmp_path, capsys):
    out = tmp_path / "sa"
    assert main(["import-shapeassembly", str(chair_programs), "--category", "chair", "--out", str(out), "--quiet"]) == 0
    before = sorted(p.name for p in (out / "chair_hier").iterdir())
    assert main(["import-shapeassembly", str(chair_programs), "--category", "chair", "--out", str(out), "--quiet",
                 "--taxonomy", "synthetic"]) == 2
    assert "holds partnet hierarchies" in capsys.readouterr().err
    assert sorted(p.name for p in (out / "chair_hier").iterdir()) == before

def test_storage_goes_to_storagefurniture_hier(tmp_path):
    src = tmp_path / "storage"
    write_program(src, "7", STORAGE)
    out = tmp_path / "sa"
    assert main(["import-shapeassembly", str(src / "7.txt"), "--category", "storage", "--out", str(out),
                 "--test-fraction", "0", "--quiet"]) == 0
    shape = StructureNetDataset(out, "train").load("storagefurniture", "7")
    assert shape.root.label == "storage_furniture" and shape.taxonomy.name == "partnet_storage"
    radius = np.linalg.norm(box_corners(shape.leaf_boxes()).reshape(-1, 3), axis=1)
    assert radius.max() == pytest.approx(1.0)


def test_a_program_whose_numbers_overflow_is_skipped(chair_programs, tmp_path, capsys, recwarn):
    write_program(chair_programs, "300", CHAIR.replace("Cuboid(1.0, 2.0, 1.0, True)", "Cuboid(1e308, 1e308, 1e308, True)"))
    write_program(chair_programs, "301", CHAIR.replace("Program_1 = Cuboid(1.0, 0.9, 1.0, True)",
                                                       "Program_1 = Cuboid(1e308, 1e308, 1e308, True)"))
    out = tmp_path / "sa"
    assert main(["import-shapeassembly", str(chair_programs), "--category", "chair", "--out", str(out), "--quiet"]) == 0
    failures = dict(line.split("\t") for line in (out / "chair_hier" / "import_failures.txt").read_text().splitlines())
    assert sorted(failures) == ["200", "300", "301"]
    assert "out of range" in failures["300"] and "overflow" in failures["301"]
    assert not (out / "chair_hier" / "300.json").exists() and not [w for w in recwarn if "overflow" in str(w.message)]


def test_a_missing_source_is_a_one_line_error(tmp_path, capsys):
    assert main(["import-shapeassembly", str(tmp_path / "missing"), "--category", "chair", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "missing: no such file or folder" in err and len(err.strip().splitlines()) == 1


def test_an_unknown_category_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["import-shapeassembly", str(tmp_path), "--category", "sofa", "--out", str(tmp_path)])
    assert info.value.code == 2 and "invalid choice" in capsys.readouterr().err


def test_a_folder_where_nothing_imports_is_an_error(tmp_path, capsys):
    src = tmp_path / "bad"
    write_program(src, "1", BROKEN)
    assert main(["import-shapeassembly", str(src), "--category", "chair", "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "no program could be imported" in capsys.readouterr().err


def test_train_reads_the_imported_folder(chair_programs, tmp_path):
    """Issue 21 item 4 (smoke): `structedit train` on an imported category folder."""
    from structedit.train import main as train_main

    from train_fixtures import TINY

    out = tmp_path / "sa"
    assert main(["import-shapeassembly", str(chair_programs), "--category", "chair", "--out", str(out), "--quiet"]) == 0
    run = tmp_path / "run"
    assert train_main(["--data", str(out / "chair_hier"), "--model", "structedit", "--neighborhood", "geo",
                       "--k", "2", "--out", str(run), "--steps", "2", "--batch-size", "2", "--threads", "1",
                       "--workers", "0", *TINY]) == 0
    assert (run / "checkpoint.pt").is_file()
