"""The training and evaluation commands never write over what they read (a checkpoint, a dataset's
files, the model they were given), restart a finished run only when asked, and turn bad numbers,
damaged checkpoints and unreadable split lists into one-line errors (exit 2), never a traceback."""
from pathlib import Path

import pytest

from structedit.cli_util import run_cli


def one_line_error(capsys, words: str) -> None:
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and "Traceback" not in err, err


@pytest.fixture
def data(tmp_path):
    """A folder that stands for a dataset: the guards act before anything is read from it."""
    folder = tmp_path / "data" / "chair_hier"
    folder.mkdir(parents=True)
    (folder / "train.txt").write_text("a\n")
    (folder / "a.json").write_text("{}")
    return folder


def test_structedit_train_writes_neither_into_its_data_nor_over_its_run(tmp_path, data, capsys):
    from structedit.train import main

    before = (data / "a.json").read_bytes()
    assert run_cli("structedit train", main, ["--data", str(data), "--out", str(tmp_path / "run"),
                                              "--export", str(data / "a.json")]) == 2
    one_line_error(capsys, "lies in the data folder")
    assert (data / "a.json").read_bytes() == before
    assert run_cli("structedit train", main, ["--data", str(data), "--out", str(data / "run")]) == 2
    one_line_error(capsys, "lies in the data folder")
    run = tmp_path / "run2"
    run.mkdir()
    (run / "checkpoint.pt").write_bytes(b"a run")
    assert run_cli("structedit train", main, ["--out", str(run), "--export", str(run / "checkpoint.pt")]) == 2
    one_line_error(capsys, "would overwrite the input")
    assert (run / "checkpoint.pt").read_bytes() == b"a run"


def test_a_damaged_run_checkpoint_is_a_one_line_error(tmp_path, capsys):
    from structedit.train import main

    run = tmp_path / "run"
    run.mkdir()
    (run / "checkpoint.pt").write_bytes(b"PK\x03\x04 truncated")
    assert run_cli("structedit train", main, ["--out", str(run), "--export", str(tmp_path / "x.pt")]) == 2
    one_line_error(capsys, "cannot read the checkpoint")


def test_a_truncated_bundle_says_so(tmp_path, capsys):
    from structedit.info import main
    from structedit.pretrained import resolve_checkpoint

    whole = Path(resolve_checkpoint("structurenet_ae", "structedit")).read_bytes()
    (tmp_path / "cut.pt").write_bytes(whole[:len(whole) // 2])  # a download that stopped half way
    assert run_cli("structedit info", main, [str(tmp_path / "cut.pt")]) == 2
    one_line_error(capsys, "truncated or damaged")


@pytest.mark.parametrize("option,value", [("--lr", "-1"), ("--lr", "nan"), ("--weight-decay", "-1"),
                                          ("--latent", "-2"), ("--hidden", "0"), ("--lr-gamma", "0")])
def test_structedit_train_checks_its_numbers(tmp_path, option, value, capsys):
    from structedit.train import build_parser

    with pytest.raises(SystemExit) as done:
        build_parser().parse_args(["--out", str(tmp_path), option, value])
    assert done.value.code == 2 and option in capsys.readouterr().err


def test_segmentation_train_neither_restarts_a_run_nor_writes_into_its_data(tmp_path, data, capsys):
    from segmentation.train import build_parser, main

    run = tmp_path / "seg"
    run.mkdir()
    (run / "last.pt").write_bytes(b"a finished run")
    assert run_cli("segmentation.train", main, ["--data", str(data), "--out", str(run)]) == 2
    one_line_error(capsys, "--resume continues it")
    assert run_cli("segmentation.train", main, ["--data", str(data), "--out", str(data / "seg")]) == 2
    one_line_error(capsys, "lies in the data folder")
    assert (run / "last.pt").read_bytes() == b"a finished run"
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--data", "d", "--checkpoint-every", "0"])


def test_imaging_train_never_writes_over_its_structurenet_or_a_file_that_is_no_cache(tmp_path, data, capsys):
    from imaging.train import main

    frozen = tmp_path / "sn.pt"
    frozen.write_bytes(b"the StructureNet")
    argv = ["--data", str(data), "--out", str(tmp_path / "run"), "--structurenet", str(frozen)]
    assert run_cli("imaging.train", main, [*argv, "--export", str(frozen)]) == 2
    one_line_error(capsys, "would overwrite the input")
    assert frozen.read_bytes() == b"the StructureNet"
    for own in ("renders.npz", "log.txt", "checkpoint.pt"):  # the run's own files, render cache included
        assert run_cli("imaging.train", main, [*argv, "--export", str(tmp_path / "run" / own)]) == 2
        one_line_error(capsys, "would overwrite the input")
    cache = tmp_path / "cache.npz"
    assert run_cli("imaging.train", main, [*argv, "--renders", str(cache), "--export", str(cache)]) == 2
    one_line_error(capsys, "would overwrite the input")
    from imaging.dataset import load_or_render

    notes = tmp_path / "notes.npz"
    notes.write_bytes(b"not an archive")
    with pytest.raises(Exception, match="not a render cache"):
        load_or_render(notes, [], [], 1, 8, 0)
    assert notes.read_bytes() == b"not an archive"


@pytest.mark.parametrize("task,model_option", [("recon", "--model"), ("segment", "--segmenter"),
                                               ("image", "--image-encoder")])
def test_evaluate_writes_its_json_over_no_input(tmp_path, data, task, model_option, capsys):
    from structedit.evaluate import main

    weights = tmp_path / "model.pt"
    weights.write_bytes(b"weights")
    base = ["--task", task, "--data", str(data.parent), model_option, str(weights)]
    assert run_cli("structedit evaluate", main, [*base, "--json", str(weights)]) == 2
    one_line_error(capsys, "would overwrite the input")
    assert run_cli("structedit evaluate", main, [*base, "--json", str(data / "results.json")]) == 2
    one_line_error(capsys, "lies in the data folder")
    assert weights.read_bytes() == b"weights" and not (data / "results.json").exists()


def test_a_split_list_that_is_not_text_is_a_one_line_error(tmp_path):
    from structedit.datasets import _read_list
    from structedit.errors import InputError

    (tmp_path / "train.txt").write_bytes(b"\x80\x81\x00abc\n")
    with pytest.raises(InputError, match="not a text"):
        _read_list(tmp_path / "train.txt")


@pytest.mark.parametrize("module,option,value", [("segmentation.train", "--batch-size", "1"),
                                                 ("imaging.cli", "--preview-size", "0"),
                                                 ("imaging.cli", "--preview-size", "100000")])
def test_sizes_a_network_or_an_image_cannot_take_are_refused_when_parsed(module, option, value, capsys):
    import importlib

    parser = importlib.import_module(module).build_parser()
    needed = ["--data", "d", "--out", "o"] if module == "segmentation.train" else ["photo.png", "--out", "o.json"]
    with pytest.raises(SystemExit) as done:
        parser.parse_args([*needed, option, value])
    err = capsys.readouterr().err
    assert done.value.code == 2 and option in err and "from " in err and len(err.strip().splitlines()) == 1


def test_two_outputs_never_name_one_file_and_images_get_image_names(tmp_path, capsys):
    from structedit.cli import main

    (tmp_path / "c.xyz").write_text("0 0 0\n")
    (tmp_path / "a.png").write_bytes(b"")
    (tmp_path / "s.json").write_text("{}")
    cases = [(["segment", str(tmp_path / "c.xyz"), "--out", str(tmp_path / "x.ply"), "--labels", str(tmp_path / "x.ply")],
              "--out and --labels name the same file"),
             (["image2shape", str(tmp_path / "a.png"), "--out", str(tmp_path / "p.png"), "--preview", str(tmp_path / "p.png")],
              "--out and --preview name the same file"),
             (["image2shape", str(tmp_path / "a.png"), "--out", str(tmp_path / "o.json"), "--preview", str(tmp_path / "p.xyz")],
              "an image file's name ends in .png"),
             (["show", str(tmp_path / "s.json"), "--out", str(tmp_path / "s.xyz")], "an image file's name ends in .png")]
    for argv, message in cases:
        assert main(argv) == 2
        one_line_error(capsys, message)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "c.xyz", "s.json"]  # nothing written
    with pytest.raises(SystemExit):
        main(["show", str(tmp_path / "s.json"), "--out", str(tmp_path / "s.png"), "--azimuth", "nan"])


def test_segment_makes_its_output_folder_or_refuses_it_before_the_work(tmp_path, capsys, monkeypatch):
    """It used to segment the cloud and then fail to write into a folder that did not exist."""
    from pathlib import Path

    import segmentation.segmenter
    from structedit.cli import main

    cloud = Path(__file__).resolve().parents[1] / "examples" / "chair.ply"
    (tmp_path / "file").write_text("")
    with monkeypatch.context() as m:
        m.setattr(segmentation.segmenter.PartSegmenter, "from_pretrained",
                  lambda *a, **k: pytest.fail("the segmenter was loaded"))
        assert main(["segment", str(cloud), "--out", str(tmp_path / "file" / "x.json")]) == 2
    one_line_error(capsys, f"--out {tmp_path / 'file' / 'x.json'}: cannot make its folder")
    assert main(["segment", str(cloud), "--out", str(tmp_path / "new" / "deep" / "x.json"), "--segmenter",
                 "segmenter", "--threads", "1"]) == 0
    assert (tmp_path / "new" / "deep" / "x.json").is_file()


@pytest.mark.parametrize("module", ["calibrate", "recogniser", "upright", "front"])
def test_the_segmenter_fits_write_nothing_into_their_data(tmp_path, data, capsys, module):
    """Their --out inside --data replaced the dataset's split list or index with a checkpoint."""
    import importlib

    main = importlib.import_module(f"segmentation.{module}").main
    assert run_cli(f"segmentation.{module}", main, ["--data", str(data.parent), "--out", str(data / "train.txt")]) == 2
    one_line_error(capsys, "lies in the data folder")
    assert (data / "train.txt").read_text() == "a\n"
