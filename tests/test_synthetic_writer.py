"""``structedit synth``: the written folder, its index, splits and tuples, and the CLI's errors."""
import json

import pytest
from synthetic_fixtures import TINY_KINDS, TINY_SOURCES, TINY_TUPLES, tiny_dataset

from structedit import load_shape
from structedit.cli import main as structedit_main
from structedit.shape import shapes_equal
from structedit.synthetic import build_shape, first_identical_variant, source_params
from structedit.synthetic.cli import main as synth_main
from structedit.synthetic.transfer import column_filename


def test_files_match_the_generator():
    root = tiny_dataset()
    for kind in TINY_KINDS:
        files = sorted(p.stem for p in (root / kind).glob("*.json"))
        assert files == [f"{i:05d}" for i in range(TINY_SOURCES * 96)]
        for i in (0, 131, 479):
            shape = load_shape(root / kind / f"{i:05d}.json")
            assert shape.taxonomy.name == "synthetic"
            expected = build_shape(kind, source_params(0, kind, i // 96), i % 96)
            assert shapes_equal(shape.root, expected.root, 1e-9)
            assert [p.id for p in shape.parts()] == list(range(shape.num_nodes()))


def test_index_and_splits():
    root = tiny_dataset()
    index = json.loads((root / "index.json").read_text())
    assert index["sources"] == TINY_SOURCES and index["train_sources"] == 3 and index["seed"] == 0
    assert index["kinds"] == list(TINY_KINDS)
    for kind in TINY_KINDS:
        data = index["data"][kind]
        assert len(data["params"]) == TINY_SOURCES
        assert data["params"][4] == source_params(0, kind, 4).to_dict()
        assert len(data["shapes"]) == TINY_SOURCES * 96
        entry = data["shapes"]["00101"]
        assert entry["source"] == 1 and entry["variant"] == 5
        assert (entry["back"], entry["leg"], entry["stretcher"], entry["arm"]) == (0, 0, 1, 2)
        assert entry["first_identical"] == f"{96 + first_identical_variant(kind, 5):05d}"
        assert data["distinct_variants"] == {"chair": 96, "sofa": 24, "stool": 8}[kind]
        train = (root / kind / "train.txt").read_text().split()
        test = (root / kind / "test.txt").read_text().split()
        assert train == [f"{i:05d}" for i in range(3 * 96)] and test == [f"{i:05d}" for i in range(3 * 96, 5 * 96)]
    # identical ids hold identical shapes: stool variant 5 (back 0, leg 0, stretcher 1, arm 2) is variant 3
    a, b = load_shape(root / "stool" / "00099.json"), load_shape(root / "stool" / "00101.json")
    assert index["data"]["stool"]["shapes"]["00101"]["first_identical"] == "00099"
    assert shapes_equal(a.root, b.root, 1e-9)


def test_transfer_files():
    root = tiny_dataset()
    index = json.loads((root / "index.json").read_text())
    assert list(index["transfer"]) == ["chair", "stool", "chair->stool"]
    assert not (root / "transfer" / "chair_to_sofa.txt").exists()
    for column in index["transfer"]:
        rows = [tuple(int(x) for x in line.split())
                for line in (root / "transfer" / column_filename(column)).read_text().splitlines()]
        assert len(rows) == TINY_TUPLES
        for a, b, c, d in rows:
            assert {a // 96, c // 96} == {3, 4} and a // 96 == b // 96 and c // 96 == d // 96
            assert a % 96 == c % 96


def test_same_seed_same_bytes(tmp_path):
    for name in ("a", "b"):
        with pytest.warns(UserWarning) as said:  # one source: no train split, no transfer tuples
            synth_main(["--out", str(tmp_path / name), "--sources", "1", "--kinds", "stool", "--workers", "1",
                        "--quiet"])
        assert len(said) == 2
    for rel in ("index.json", "stool/00017.json", "stool/train.txt", "stool/test.txt", "transfer/stool.txt"):
        assert (tmp_path / "a" / rel).read_bytes() == (tmp_path / "b" / rel).read_bytes()
    assert not (tmp_path / "a" / "chair").exists()
    assert (tmp_path / "a" / "transfer" / "stool.txt").read_text() == ""  # one source: no test pairs


def test_refuses_a_non_empty_folder(tmp_path, capsys):
    (tmp_path / "keep.txt").write_text("x")
    code = structedit_main(["synth", "--out", str(tmp_path), "--sources", "1", "--kinds", "stool", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "not empty" in err and "--overwrite" in err and len(err.strip().splitlines()) == 1
    code = structedit_main(["synth", "--out", str(tmp_path), "--sources", "1", "--kinds", "stool", "--quiet",
                            "--workers", "1", "--overwrite"])
    assert code == 0 and (tmp_path / "keep.txt").exists() and (tmp_path / "stool" / "00095.json").exists()


@pytest.mark.parametrize("args, message", [
    (["--sources", "0"], "--sources"),
    (["--workers", "0"], "--workers"),
    (["--tuples", "-1"], "--tuples"),
])
def test_bad_arguments(tmp_path, capsys, args, message):
    code = structedit_main(["synth", "--out", str(tmp_path / "x"), "--kinds", "stool", "--quiet", *args])
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.startswith("structedit synth: error:")


def test_out_is_a_file(tmp_path, capsys):
    (tmp_path / "f").write_text("")
    assert structedit_main(["synth", "--out", str(tmp_path / "f"), "--sources", "1", "--quiet"]) == 2
    assert "not a folder" in capsys.readouterr().err


def test_unknown_kind_is_an_argparse_error(tmp_path):
    with pytest.raises(SystemExit) as e:
        synth_main(["--out", str(tmp_path), "--kinds", "bench"])
    assert e.value.code == 2


@pytest.mark.parametrize("sources, warned", [(1, ("the train split is empty", "no edit-transfer tuples")),
                                             (4, ("no edit-transfer tuples",)), (5, ())])
def test_small_splits_are_said(tmp_path, capsys, sources, warned):
    code = structedit_main(["synth", "--out", str(tmp_path / "x"), "--sources", str(sources), "--kinds", "stool",
                            "--workers", "1", "--quiet"])
    warnings = [line for line in capsys.readouterr().err.splitlines() if line.startswith("structedit synth: warning:")]
    assert code == 0 and len(warnings) == len(warned)
    assert all(text in line for text, line in zip(warned, warnings))
    tuples = (tmp_path / "x" / "transfer" / "stool.txt").read_text()
    assert (tuples == "") == ("no edit-transfer tuples" in warned)


@pytest.mark.parametrize("existing", [False, True])
def test_a_stopped_run_leaves_no_partial_set(tmp_path, monkeypatch, capsys, existing):
    """Ctrl-C (or SIGTERM, or a kill) part-way: a new ``--out`` does not appear, and an existing one
    keeps what it held; no staging folder is left."""
    from structedit.synthetic import writer

    out = tmp_path / "set"
    if existing:
        out.mkdir()
        (out / "index.json").write_text("old")
    real, calls = writer.write_block, []

    def stopping(task):
        calls.append(task)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(task)

    monkeypatch.setattr(writer, "write_block", stopping)
    args = ["synth", "--out", str(out), "--sources", "2", "--kinds", "stool", "--workers", "1", "--quiet"]
    assert structedit_main(args + ["--overwrite"] * existing) == 130
    assert "interrupted" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == (["set"] if existing else [])
    if existing:
        assert [p.name for p in out.iterdir()] == ["index.json"] and (out / "index.json").read_text() == "old"


@pytest.mark.parametrize("content", [b"PK\x03\x04\xff\xfe binary", b"[1, 2]", b"{not json"])
def test_a_damaged_index_is_a_one_line_error(tmp_path, content):
    from structedit.datasets import SynthDataset
    from structedit.errors import InputError

    (tmp_path / "index.json").write_bytes(content)
    with pytest.raises(InputError, match="index"):
        SynthDataset(tmp_path, "train")
